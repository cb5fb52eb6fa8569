"""Round trips of every message and rejection of malformed payloads."""

from __future__ import annotations

import math
import typing

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shipsim.common import codec
from shipsim.common.arrays import WIRE_DTYPES
from shipsim.common.messages import MESSAGES, REGISTRY, LidarScan, Mission, TwinShaft, VesselState
from strategies import model_strategy

ALL = st.sampled_from(MESSAGES).flatmap(model_strategy)


def scan(n=720, dtype="<f4", **kw):
    ranges = np.linspace(0.5, 40.0, n).astype(dtype)
    ranges[::7] = np.inf
    base = dict(
        stamp=1.5,
        seq=7,
        vessel_id="otter1",
        angle_first=math.pi,
        angle_increment=-math.pi / 360,
        range_min=0.1,
        range_max=50.0,
        ranges=ranges,
    )
    return LidarScan(**{**base, **kw})


def state(**kw):
    base = dict(
        stamp=0.2,
        seq=1,
        vessel_id="v1",
        kind="otter",
        x=1.0,
        y=-2.0,
        psi=0.3,
        actuators=TwinShaft(shaft_speed_port=10.0, shaft_speed_starboard=-5.0),
    )
    return VesselState(**{**base, **kw})


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(ALL)
def test_every_message_round_trips(msg):
    payload = codec.encode(msg)
    back = codec.decode(payload, type(msg))
    assert back == msg
    assert codec.decode(payload) == msg  # through the registry too
    assert codec.encode(back) == payload  # byte-identical re-encoding (determinism)


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(ALL)
def test_fast_encoding_gives_the_serializers_bytes(msg):
    """The codec's fast path (common/wiredump.py) writes what pydantic's serializer writes."""
    assert codec.encode(msg) == codec.encode_slow(msg)


def test_the_hot_messages_take_the_fast_path():
    from shipsim.common import wiredump
    from shipsim.common.messages import Guidance, StepDone, Tick, Verdict

    fast = [m for m in MESSAGES if wiredump.dumper(m) is not None]
    assert {VesselState, LidarScan, Guidance, Verdict, StepDone, Tick} <= set(fast)
    assert REGISTRY["shipsim.WorldGeometry/1"] not in fast  # a list of obstacles: pydantic's


def test_an_int_given_for_a_float_is_encoded_as_a_float():
    msg = state(x=3, stamp=1)
    assert codec.encode(msg) == codec.encode_slow(msg)
    assert isinstance(msgpack.unpackb(codec.encode(msg))["x"], float)


def test_payload_is_a_map_with_schema_first_and_arrays_as_raw_bytes():
    s = scan(n=720, dtype="<f4")
    body = msgpack.unpackb(codec.encode(s), raw=False)
    assert next(iter(body)) == "schema" and body["schema"] == "shipsim.LidarScan/1"
    assert body["ranges"]["dtype"] == "<f4" and body["ranges"]["shape"] == [720]
    assert isinstance(body["ranges"]["data"], bytes) and len(body["ranges"]["data"]) == 720 * 4
    assert np.array_equal(np.frombuffer(body["ranges"]["data"], "<f4"), s.ranges)


@pytest.mark.parametrize("dtype", ["<f4", "<f8"])
def test_inf_survives_and_decoded_arrays_are_read_only(dtype):
    back = codec.decode(codec.encode(scan(dtype=dtype)), LidarScan)
    assert back.ranges.dtype == np.dtype(dtype)
    assert np.isinf(back.ranges[::7]).all()
    assert not back.ranges.flags.writeable


def test_big_endian_input_is_sent_little_endian():
    ranges = np.arange(4, dtype=">f8")
    back = codec.decode(codec.encode(scan(ranges=ranges)), LidarScan)
    assert back.ranges.dtype.str == "<f8" and np.array_equal(back.ranges, [0, 1, 2, 3])


def test_encoding_string_names_schema():
    assert codec.encoding_of(LidarScan) == "application/msgpack;shipsim.LidarScan/1"
    assert all(codec.encoding_of(m).startswith("application/msgpack;shipsim.") for m in MESSAGES)


# --------------------------------------------------------------------------- malformed


def _body(msg) -> dict:
    return msgpack.unpackb(codec.encode(msg), raw=False)


def _pack(body) -> bytes:
    return msgpack.packb(body, use_bin_type=True)


def _reject(payload, expected=LidarScan) -> str:
    with pytest.raises(codec.DecodeError) as info:
        codec.decode(payload, expected)
    assert info.value.reason and "\n" not in info.value.reason
    return info.value.reason


@settings(max_examples=2000)
@given(st.binary(max_size=300))
def test_random_bytes_give_decode_error_only(data):
    for expected in (None, LidarScan, VesselState):
        try:
            codec.decode(data, expected)
        except codec.DecodeError:
            pass


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(ALL, st.data())
def test_truncated_payloads_are_rejected(msg, data):
    payload = codec.encode(msg)
    cut = data.draw(st.integers(0, len(payload) - 1))
    with pytest.raises(codec.DecodeError):
        codec.decode(payload[:cut], type(msg))


@settings(max_examples=500, suppress_health_check=[HealthCheck.too_slow])
@given(ALL, st.data())
def test_field_of_wrong_type_is_rejected(msg, data):
    body = _body(msg)
    field = data.draw(st.sampled_from(sorted(k for k in body if k != "schema")))
    original = body[field]
    nullable = type(None) in typing.get_args(type(msg).model_fields[field].annotation)  # Tick.through
    wrong = data.draw(
        st.one_of(
            st.text(max_size=5), st.binary(max_size=5), st.lists(st.integers(-(2**31), 2**31), max_size=2), st.none()
        ).filter(lambda w: type(w) is not type(original) and not (w is None and nullable))
    )
    body[field] = wrong
    with pytest.raises(codec.DecodeError):
        codec.decode(_pack(body), type(msg))


def test_wrong_schema_name_and_version():
    body = _body(scan())
    assert "expected shipsim.LidarScan/1" in _reject(_pack({**body, "schema": "shipsim.VesselState/1"}))
    assert "version 2 is not supported" in _reject(_pack({**body, "schema": "shipsim.LidarScan/2"}))
    assert "not of the form" in _reject(_pack({**body, "schema": "LidarScan"}))
    assert "unknown schema" in _reject(_pack({**body, "schema": "shipsim.Nope/1"}), None)
    assert "no 'schema'" in _reject(_pack({k: v for k, v in body.items() if k != "schema"}))
    assert "not a map" in _reject(_pack([1, 2, 3]))


def test_extra_or_missing_field_is_rejected():
    body = _body(state())
    assert "extra" in _reject(_pack({**body, "speed": 1.0}), VesselState).lower()
    del body["psi"]
    assert "psi" in _reject(_pack(body), VesselState)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_rejected_in_finite_fields(value):
    assert "x" in _reject(_pack({**_body(state()), "x": value}), VesselState)


def test_nan_rejected_in_ranges_but_inf_allowed():
    r = np.ones(10, "<f4")
    r[3] = np.nan
    body = _body(scan(n=10))
    body["ranges"]["data"] = r.tobytes()
    assert "NaN" in _reject(_pack(body))


def test_nan_rejected_in_finite_arrays():
    body = {
        "schema": "shipsim.Mission/1",
        "stamp": 0.0,
        "seq": 0,
        "vessel_id": "a",
        "waypoints": {"dtype": "<f8", "shape": [1, 2], "data": np.array([[np.inf, 0]]).tobytes()},
        "goal": {"x": 1.0, "y": 2.0},
        "acceptance_radius": 1.0,
    }
    assert "NaN or Inf" in _reject(_pack(body), Mission)


@pytest.mark.parametrize(
    "ranges, fragment",
    [
        ({"dtype": "<f4", "shape": [10], "data": b"\0" * 39}, "needs 40"),
        ({"dtype": "<f4", "shape": [2**40], "data": b""}, "exceed the limit"),
        ({"dtype": "<f4", "shape": [-1], "data": b""}, "non-negative"),
        ({"dtype": "<f4", "shape": [2, 5], "data": b"\0" * 40}, "dimension"),
        ({"dtype": "|O", "shape": [1], "data": b"\0" * 8}, "dtype must be one of"),
        ({"dtype": "<i4", "shape": [1], "data": b"\0" * 4}, "dtype must be one of"),
        ({"dtype": "<f4", "shape": [1], "data": "abcd"}, "raw bytes"),
        ({"dtype": "<f4", "shape": [1], "data": b"\0" * 4, "extra": 1}, "exactly the keys"),
        ([1.0, 2.0], "array map"),
    ],
)
def test_bad_arrays_are_rejected(ranges, fragment):
    assert fragment in _reject(_pack({**_body(scan(n=10)), "ranges": ranges}))


def test_oversized_payload_parts_are_rejected_while_unpacking():
    huge = _pack({**_body(scan(n=10)), "vessel_id": "a" * (2 * 1024 * 1024)})
    assert "msgpack" in _reject(huge)


def test_wrong_ids_are_rejected():
    for bad in ["a/b", "*", "**", "a b", "", "x" * 65, "v1\n"]:
        _reject(_pack({**_body(state()), "vessel_id": bad}), VesselState)


def test_strict_types_no_coercion():
    _reject(_pack({**_body(state()), "x": "1.0"}), VesselState)
    _reject(_pack({**_body(state()), "x": True}), VesselState)
    _reject(_pack({**_body(scan()), "seq": -1}))
    _reject(_pack({**_body(scan()), "seq": 1.5}))


def test_int_is_accepted_for_float_fields():
    # Many msgpack encoders write 0.0 as the integer 0: that must not be an error.
    back = codec.decode(_pack({**_body(state()), "x": 3}), VesselState)
    assert back.x == 3.0 and isinstance(back.x, float)


def test_decode_of_non_bytes_is_a_decode_error():
    for thing in (None, 42, "text", [1]):
        _reject(thing)


def test_every_array_dtype_is_covered_by_some_message():
    from shipsim.common.arrays import ArraySpec

    used = set()
    for m in REGISTRY.values():
        for f in m.model_fields.values():
            used.update(d for meta in f.metadata if isinstance(meta, ArraySpec) for d in meta.dtypes)
    assert used <= set(WIRE_DTYPES)
    assert {"<f4", "<f8", "|u1"} <= used


def test_a_flood_of_nested_containers_is_refused_without_building_them():
    nested = b"\xdd" + (200_000).to_bytes(4, "big") + b"\x90" * 200_000  # 200k empty arrays in one
    assert "more than" in _reject(nested)
    deep = b"\x91" * 100_000 + b"\x90"  # deeply nested
    _reject(deep)


def test_reasons_stay_on_one_line_whatever_the_payload_says():
    for schema in ("shipsim.X\n/1", "a\nb", "shipsim.LidarScan\n/1"):
        reason = _reject(_pack({**_body(scan(n=4)), "schema": schema}))
        assert "\n" not in reason
