"""Malformed payloads for a key, as a stray or hostile client would send them.

Each generator takes a valid message of the key's type (the template) and a
``numpy.random.Generator`` and returns bytes that every shipsim subscriber must reject.
:func:`payloads` cycles through all of them; a self-check (``test_fuzz`` decodes every
payload in-process first) keeps the set honest: a payload that decodes is a generator bug.
"""

from __future__ import annotations

import math

import msgpack
import numpy as np

from shipsim.common import codec
from shipsim.common.messages import Message


def _doc(template: Message) -> dict:
    return msgpack.unpackb(codec.encode(template))


def random_bytes(t, rng):
    return rng.bytes(int(rng.integers(0, 300)))


def truncated(t, rng):
    raw = codec.encode(t)
    return raw[: int(rng.integers(1, len(raw)))]


def wrong_shape(t, rng):
    return msgpack.packb([[1, 2, 3], {"a": None}, "x", 7][int(rng.integers(0, 4))])


def missing_field(t, rng):
    d = _doc(t)
    fields = [k for k, f in type(t).model_fields.items() if f.is_required() and k in d]
    del d[fields[int(rng.integers(0, len(fields)))]]
    return msgpack.packb(d)


def wrong_schema(t, rng):
    d = _doc(t)
    name, version = t.SCHEMA.rsplit("/", 1)
    d["schema"] = [f"{name}/{int(version) + 1}", "shipsim.Nope/1", "", 5, name][int(rng.integers(0, 5))]
    return msgpack.packb(d)


def wrong_vessel(t, rng):
    d = _doc(t)
    d["vessel_id"] = ["intruder", "own*", "own/x", "**", ""][int(rng.integers(0, 5))]
    return msgpack.packb(d)


def non_finite(t, rng):
    d = _doc(t)
    floats = [k for k, v in d.items() if isinstance(v, float) and k != "stamp"] or ["stamp"]
    d[floats[int(rng.integers(0, len(floats)))]] = [math.nan, math.inf, -math.inf][int(rng.integers(0, 3))]
    if not floats or floats == ["stamp"]:
        d["stamp"] = math.nan
    return msgpack.packb(d)


def bad_array(t, rng):
    d = _doc(t)
    arrays = [k for k, v in d.items() if isinstance(v, dict) and "dtype" in v]
    if not arrays:  # no array in this message: a string that no schema allows instead
        return huge_string(t, rng)
    k = arrays[int(rng.integers(0, len(arrays)))]
    d[k] = dict(d[k])
    choice = int(rng.integers(0, 4))
    if choice == 0:
        d[k]["shape"] = [-1]
    elif choice == 1:
        d[k]["shape"] = [10**9]
    elif choice == 2:
        d[k]["dtype"] = "|O"
    else:
        d[k]["data"] = d[k]["data"][:-1]
    return msgpack.packb(d)


def huge_string(t, rng):
    d = _doc(t)
    key = "vessel_id" if "vessel_id" in d else "schema"
    d[key] = "x" * int(rng.integers(1000, 20_000))
    return msgpack.packb(d)


GENERATORS = (
    random_bytes,
    truncated,
    wrong_shape,
    missing_field,
    wrong_schema,
    wrong_vessel,
    non_finite,
    bad_array,
    huge_string,
)


def payloads(template: Message, n: int, seed: int) -> list[bytes]:
    """``n`` malformed payloads, every generator in turn, from ``numpy.random.SeedSequence(seed)``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    return [GENERATORS[i % len(GENERATORS)](template, rng) for i in range(n)]
