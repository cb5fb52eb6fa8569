"""Schema-valid payloads with extreme values, generated from the JSON Schemas alone.

May touch: hypothesis, msgpack. No Zenoh.

``shipsim schema --out DIR`` writes one JSON Schema per message (:mod:`shipsim.common.schema`);
:func:`payload_strategy` turns one of them into a hypothesis strategy for msgpack payloads
that the schema accepts, the way a client in another language that trusts the schema would
build them:

- every field from its schema node (:func:`from_schema`: types, bounds, patterns, enums,
  consts, required and optional properties, ``anyOf``/``oneOf`` variants, ``$ref``), with
  every bounded number drawn at its bounds half of the time (stamps at 0 and at the
  largest, seq at 0 and 2^64-1, coordinates at the edge of the frame, speeds at their
  limits) and unbounded ones among the largest and smallest floats;
- every array field (``{dtype, shape, data}`` with ``data`` msgpack bin, which JSON cannot
  type) as a dtype of the field's enum, a shape of its rank with sizes from the smallest to
  the largest the schema allows and ``data`` exactly the bytes that shape needs, holding
  extreme values (0, +/-max, +/-inf, NaN, subnormals);
- the id fields set, half of the time, to the vessel or service of the key the payload is
  sent on (else anything the pattern allows), so that payloads get past the key check and
  reach the services' code.

The schema does not say everything the models check (NaN in array bytes, the number of
elements against a fixed trailing size, ``through >= step``): such payloads are valid for
the schema and rejected by the decoder, which is the point: any payload that decodes is
handled, and any that does not is counted. :func:`expected_rejection` says which is which,
in-process.

Why not the ``hypothesis-jsonschema`` package: its last release (0.23.1, 2024) calls a
hypothesis internal (``conjecture.utils.many``) that current hypothesis (6.17x, which the
test extra installs) no longer has, so every strategy fails on its first draw; Schemathesis
dropped it for that reason (schemathesis/schemathesis#4454). The shipsim schemas use a
small subset of JSON Schema (pydantic's output), covered here in a few lines.
"""

from __future__ import annotations

import copy
import json
import math
import re
import struct
import sys
from pathlib import Path
from typing import Any

import msgpack
from hypothesis import strategies as st

_ARRAY = "__shipsim_ndarray_{}__"
_DTYPE_SIZE = {"<f4": 4, "<f8": 8, "|u1": 1, "<u1": 1, "<i4": 4, "<u4": 4}
_FLOAT_EXTREMES = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    sys.float_info.max,
    -sys.float_info.max,
    sys.float_info.min,
    5e-324,
    math.inf,
    -math.inf,
    math.nan,
    1e300,
    -1e300,
]


def load_schemas(folder: Path) -> dict[str, dict]:
    """Every ``*.schema.json`` of ``folder`` (as ``shipsim schema --out`` writes them), by title."""
    out = {}
    for f in sorted(Path(folder).glob("*.schema.json")):
        doc = json.loads(f.read_text())
        out[doc["title"]] = doc
    return out


def _is_array(node: dict) -> bool:
    props = node.get("properties", {})
    return node.get("type") == "object" and set(props) == {"dtype", "shape", "data"} and "x-msgpack" in props["data"]


def _prepare(node: Any, arrays: list[dict]) -> Any:
    """A copy of a schema node with array fields replaced by placeholders (recorded in
    ``arrays``) and bounded numbers biased towards their bounds."""
    if isinstance(node, list):
        return [_prepare(v, arrays) for v in node]
    if not isinstance(node, dict):
        return node
    if _is_array(node):
        arrays.append(node)
        return {"const": _ARRAY.format(len(arrays) - 1)}
    out = {k: _prepare(v, arrays) for k, v in node.items() if k not in ("description", "title", "default")}
    if out.get("type") in ("number", "integer"):
        edges = []
        for key in ("minimum", "maximum"):
            if key in out:
                edges.append(out[key])
        if "exclusiveMinimum" in out and out.get("type") == "number":
            edges.append(math.nextafter(out["exclusiveMinimum"], math.inf))
        if "exclusiveMaximum" in out and out.get("type") == "number":
            edges.append(math.nextafter(out["exclusiveMaximum"], -math.inf))
        if out.get("type") == "number" and not edges:  # unbounded: the far ends of the floats
            edges = [sys.float_info.max, -sys.float_info.max, 1e300, -1e300]
        if edges:
            if out.get("type") == "integer":
                edges = [int(e) for e in edges]
            return {"anyOf": [out, {"enum": sorted(set(edges))}]}
    return out


def _array_strategy(node: dict) -> st.SearchStrategy:
    """``{dtype, shape, data}`` maps for one array field, valid for its schema: the field's
    dtypes, its fixed sizes (``const`` in ``shape.prefixItems``), free sizes from the
    smallest to the largest allowed (a product of sizes may still exceed the element budget:
    the model rejects that), and values within the range ``data``'s description states
    (``finite values within +/-1e+07``) most of the time, at every extreme otherwise (bytes
    have no JSON type: the schema cannot forbid NaN in them)."""
    props = node["properties"]
    dtypes = props["dtype"]["enum"]
    dims = props["shape"]["prefixItems"]
    fixed_dims = [d.get("const") for d in dims]
    biggest = max(d.get("maximum", 0) for d in dims)
    # Sizes within the schema's bounds: mostly small (cheap to send), and the edges.
    sizes = [
        None
        if d.get("const") is not None
        else st.one_of(
            st.integers(d.get("minimum", 0), min(d.get("minimum", 0) + 8, d.get("maximum", 8))),
            st.sampled_from(sorted({d.get("minimum", 0), d.get("minimum", 0) + 1, d.get("maximum", 8)})),
        )
        for d in dims
    ]
    text = props["data"].get("description", "")
    bound = re.search(r"within \+/-([0-9.e+-]+)", text)
    limit = float(bound.group(1)) if bound else sys.float_info.max
    finite = "finite values" in text

    @st.composite
    def build(draw):
        dtype = draw(st.sampled_from(dtypes))
        as_described = draw(st.sampled_from([True, True, True, False]))
        shape = [d if d is not None else draw(sizes[i]) for i, d in enumerate(fixed_dims)]
        size = _DTYPE_SIZE[dtype]
        if math.prod(shape) * size > 2_000_000:  # keep a payload sendable: the largest that fits
            shape = [1 if d is None else d for d in fixed_dims]
            shape[0] = max(dims[0].get("minimum", 0), min(biggest, 2_000_000 // (size * math.prod(shape[1:] or [1]))))
        n = math.prod(shape)
        if dtype in ("<f4", "<f8"):
            fmt = "<f" if dtype == "<f4" else "<d"
            top = min(limit, 3.4028234663852886e38 if dtype == "<f4" else sys.float_info.max)
            valid = (
                st.floats(-top, top, width=32 if dtype == "<f4" else 64).filter(math.isfinite)
                if finite
                else st.floats(allow_nan=False, width=32 if dtype == "<f4" else 64)
            )
            edges = [0.0, top, -top, 5e-324 if dtype == "<f8" else 1.4e-45] + ([] if finite else [math.inf, -math.inf])
            pool = st.one_of(st.sampled_from(edges), valid) if as_described else st.sampled_from(_FLOAT_EXTREMES)

            def pack(v: float) -> bytes:
                try:
                    return struct.pack(fmt, v)
                except OverflowError:  # beyond float32: its infinity
                    return struct.pack(fmt, math.copysign(math.inf, v))

            one = pack(draw(pool))
            data = bytearray(one * n)
            if n:  # a few other values scattered in
                for i in draw(st.lists(st.integers(0, n - 1), max_size=8)):
                    data[i * size : (i + 1) * size] = pack(draw(pool))
            data = bytes(data)
        else:
            data = bytes([draw(st.sampled_from([0, 1, 2, 127, 255]))]) * (n * size)
        return {"dtype": dtype, "shape": shape, "data": data}

    return build()


def _fill(doc: Any, arrays: list[st.SearchStrategy], draw) -> Any:
    if isinstance(doc, str) and doc.startswith("__shipsim_ndarray_"):
        return draw(arrays[int(doc.split("_")[-3])])
    if isinstance(doc, dict):
        return {k: _fill(v, arrays, draw) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_fill(v, arrays, draw) for v in doc]
    return doc


def _msgpack_ints(doc: Any) -> Any:
    """``doc`` with every integer clamped to what msgpack carries (-2^63 .. 2^64-1): an
    unbounded integer (health details, parameter overrides) is drawn from all of them."""
    if isinstance(doc, bool):
        return doc
    if isinstance(doc, int):
        return min(max(doc, -(2**63)), 2**64 - 1)
    if isinstance(doc, dict):
        return {k: _msgpack_ints(v) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_msgpack_ints(v) for v in doc]
    return doc


def from_schema(node: dict, defs: dict | None = None) -> st.SearchStrategy:
    """Values valid for one JSON Schema node of the subset the shipsim schemas use."""
    defs = node.get("$defs", {}) if defs is None else defs
    if "$ref" in node:
        return st.deferred(lambda: from_schema(defs[node["$ref"].rsplit("/", 1)[-1]], defs))
    if "const" in node:
        return st.just(node["const"])
    if "enum" in node:
        return st.sampled_from(node["enum"])
    for key in ("anyOf", "oneOf"):
        if key in node:
            return st.one_of([from_schema(v, defs) for v in node[key]])
    kind = node.get("type")
    if kind == "null":
        return st.none()
    if kind == "boolean":
        return st.booleans()
    if kind == "integer":
        return st.integers(node.get("minimum"), node.get("maximum"))
    if kind == "number":
        lo = node.get("minimum", node.get("exclusiveMinimum"))
        hi = node.get("maximum", node.get("exclusiveMaximum"))
        return st.floats(
            lo,
            hi,
            exclude_min="exclusiveMinimum" in node,
            exclude_max="exclusiveMaximum" in node,
            allow_nan=False,
            allow_infinity=False,
        )
    if kind == "string":
        if "pattern" in node:
            return st.from_regex(node["pattern"], fullmatch=True).filter(
                lambda t: len(t) <= node.get("maxLength", len(t))
            )
        return st.text(min_size=node.get("minLength", 0), max_size=min(node.get("maxLength", 64), 64))
    if kind == "array":
        lo = node.get("minItems", 0)
        return st.lists(
            from_schema(node.get("items", {}), defs), min_size=lo, max_size=max(lo, min(node.get("maxItems", 4), 4))
        )
    if kind == "object" or "properties" in node:
        props = node.get("properties", {})
        required = set(node.get("required", ()))
        fixed = st.fixed_dictionaries(
            {k: from_schema(v, defs) for k, v in props.items() if k in required},
            optional={k: from_schema(v, defs) for k, v in props.items() if k not in required},
        )
        extra = node.get("additionalProperties", True)
        if not isinstance(extra, dict):
            return fixed
        names = st.text(max_size=min(node.get("propertyNames", {}).get("maxLength", 32), 32))
        more = st.dictionaries(names, from_schema(extra, defs), max_size=min(node.get("maxProperties", 4), 4))
        return st.tuples(more, fixed).map(lambda pair: {**pair[0], **pair[1]})
    return st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8))  # {}: anything


def payload_strategy(
    schema: dict, *, vessel_id: str | None = None, service: str | None = None
) -> st.SearchStrategy[bytes]:
    """msgpack payloads valid for the JSON Schema ``schema`` (see the module docstring);
    ``vessel_id`` / ``service``: the owner named by the key they will be sent on."""
    arrays: list[dict] = []
    schema = copy.deepcopy(schema)
    name = schema.get("properties", {}).get("schema", {})
    if "enum" in name:  # a message that decodes older versions: payloads of its current one (the
        name["const"] = name.pop("enum")[0]  # older names are for payloads without the newer fields)
    prepared = _prepare(schema, arrays)
    docs = from_schema(prepared)
    array_strategies = [_array_strategy(a) for a in arrays]

    @st.composite
    def build(draw):
        doc = _fill(draw(docs), array_strategies, draw)
        if vessel_id is not None and "vessel_id" in doc and draw(st.booleans()):
            doc["vessel_id"] = vessel_id
        if service is not None and "service" in doc and draw(st.booleans()):
            doc["service"] = service
        return msgpack.packb(_msgpack_ints(doc), use_bin_type=True)

    return build()


def draw_payloads(
    schema: dict, n: int, *, vessel_id: str | None = None, service: str | None = None, seed: int | None = None
) -> list[bytes]:
    """``n`` payloads of :func:`payload_strategy`: the same ones every time without ``seed``
    (hypothesis derandomized, as CI wants), others for each ``seed``."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as with_seed

    out: list[bytes] = []

    @settings(
        max_examples=n,
        database=None,
        derandomize=seed is None,
        phases=[Phase.generate],
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(payload_strategy(schema, vessel_id=vessel_id, service=service))
    def collect(payload):
        out.append(payload)

    (collect if seed is None else with_seed(seed)(collect))()
    return out[:n]


def expected_rejection(payload: bytes, key: str, message_type, check=None) -> bool:
    """Whether a typed subscription of ``message_type`` on ``key`` (with its service's own
    ``check``) rejects ``payload``: the decoder, then the key's owner, then the check."""
    from shipsim.common import codec
    from shipsim.common.bus import key_mismatch

    try:
        msg = codec.decode(payload, message_type)
    except codec.DecodeError:
        return True
    return bool(key_mismatch(key, msg) or (check and check(key, msg)))


#: The subscribers of a realtime run that check stamps (common/stamps.py; the viewer where a
#: launcher gave it the run's origin, as `shipsim run` and `shipsim up` do).
GUARDED = ("world", "dynamics", "lidar", "autonomy", "supervisor", "viewer")
#: How far from the run's clock a stamp is sent (nearer ones would depend on the guard's state).
CLEAR_OF_THE_CLOCK_S = 100.0


def sendable(payload: bytes, message_type, clock: float) -> bool:
    """Whether to send ``payload`` while the run is at ``clock`` (s): a message whose stamp
    runs with the simulation only with a stamp far ahead of it, so every guarded subscriber
    rejects it whatever its state."""
    import msgpack

    from shipsim.common.stamps import TIME_SERIES

    return (
        message_type not in TIME_SERIES or msgpack.unpackb(payload, raw=False)["stamp"] > clock + CLEAR_OF_THE_CLOCK_S
    )


def expected_in_realtime(payload: bytes, key: str, message_type, check, service: str) -> bool:
    """Whether ``service``'s subscription rejects a :func:`sendable` payload in realtime: a
    guarded subscriber any message of a timed type (its stamp is far ahead), the others as
    :func:`expected_rejection` says."""
    from shipsim.common.stamps import TIME_SERIES

    return (message_type in TIME_SERIES and service in GUARDED) or expected_rejection(payload, key, message_type, check)


def realtime_subscriptions(run: str, vid: str, actuators: str = "twin_shaft") -> tuple[list, list]:
    """What the services of a realtime ``shipsim run`` subscribe to, as two phases of
    ``(topic, key, message type, {service: its own check beyond the key's owner})``: phase 1
    the keys whose valid messages cannot end a run, phase 2 those that could if their stamps
    were believed (a state stamped past the time limit, a contact that begins, a guidance
    "complete").
    ``actuators``: the kind the vessel's dynamics takes (the Otter: twin_shaft)."""
    from shipsim.common import keys
    from shipsim.common.messages import (
        ActuatorCommand,
        Clearance,
        Contact,
        Fleet,
        Guidance,
        LidarScan,
        Mission,
        VesselState,
        WorldGeometry,
    )

    def dynamics_check(key, msg):
        return None if msg.actuators.kind == actuators else f"not a {actuators} command"

    phase1 = [
        ("cmd", keys.cmd(run, vid), ActuatorCommand, {"dynamics": dynamics_check, "supervisor": None}),
        ("scan", keys.scan(run, vid), LidarScan, {"autonomy": None, "viewer": None}),
        ("clearance", keys.clearance(run, vid), Clearance, {"viewer": None, "supervisor": None}),
        ("mission", keys.mission(run, vid), Mission, {"viewer": None}),
        ("geometry", keys.geometry(run), WorldGeometry, {"viewer": None}),
        ("fleet", keys.fleet(run), Fleet, {"viewer": None}),
    ]
    phase2 = [
        (
            "state",
            keys.state(run, vid),
            VesselState,
            {"world": None, "lidar": None, "autonomy": None, "viewer": None, "supervisor": None},
        ),
        ("guidance", keys.guidance(run, vid), Guidance, {"world": None, "viewer": None, "supervisor": None}),
        ("contact", keys.contact(run, vid), Contact, {"viewer": None, "supervisor": None}),
    ]
    return phase1, phase2


#: Every service of a realtime ``shipsim run`` (the recorder rejects nothing: it keeps all).
RUN_SERVICES = ("world", "dynamics", "lidar", "autonomy", "viewer", "supervisor", "recorder")
