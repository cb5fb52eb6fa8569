"""Every number a service uses is range-checked by the message contract: a payload that
decodes carries nothing a service cannot compute with or record (MCAP times are unsigned
64-bit nanoseconds)."""

from __future__ import annotations

import math

import msgpack
import numpy as np
import pydantic
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shipsim.common import codec, messages
from shipsim.common.mcapfile import MAX_TIME_NS, stamp_ns
from shipsim.common.messages import MAX_DISTANCE, MAX_STAMP, MESSAGES
from shipsim.common.schema import json_schema
from strategies import model_strategy

HOSTILE_STAMPS = [
    2**64 - 1,
    1e11,
    MAX_STAMP * (1 + 1e-15) + 1.0,
    1e308,
    -1e-9,
    -1.0,
    math.nan,
    math.inf,
    -math.inf,
    "1.0",
    None,
    True,
    [1.0],
]
#: Numbers that may stay unbounded on one side: +inf is a valid clearance ("nothing near"),
#: and free-form health details and parameter overrides are bounded by their own readers
#: (the dynamics' parameter checks) and never computed with by anyone else.
UNBOUNDED = {
    ("Clearance", "properties/min_clearance"),
    ("Health", "properties/details"),
    ("Fleet", "$defs/VesselInfo/properties/overrides"),
}


def test_the_largest_stamp_fits_mcap_time():
    assert stamp_ns(MAX_STAMP) is not None and MAX_STAMP * 1e9 <= MAX_TIME_NS


@pytest.mark.parametrize("m", MESSAGES, ids=lambda m: m.__name__)
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_stamp_outside_zero_to_max_stamp_is_rejected_by_every_message(m, data):
    doc = msgpack.unpackb(codec.encode(data.draw(model_strategy(m))))
    for stamp in (0.0, 0, MAX_STAMP):
        assert codec.decode(msgpack.packb({**doc, "stamp": stamp}), m).stamp == stamp
    for stamp in HOSTILE_STAMPS:
        with pytest.raises(codec.DecodeError):
            codec.decode(msgpack.packb({**doc, "stamp": stamp}), m)
    for seq in (-1, -(2**63), 1.5, "0"):
        with pytest.raises(codec.DecodeError):
            codec.decode(msgpack.packb({**doc, "seq": seq}), m)


def _numbers(node, path=""):
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer"):
            yield path, node
        for key, value in node.items():
            yield from _numbers(value, f"{path}/{key}" if path else key)
    elif isinstance(node, list):
        for value in node:
            yield from _numbers(value, path)


@pytest.mark.parametrize("m", MESSAGES, ids=lambda m: m.__name__)
def test_every_number_in_every_schema_has_both_bounds(m):
    """The JSON Schema (what other languages see) bounds every number, array sizes included."""
    loose = []
    for path, node in _numbers(json_schema(m)):
        if any(m.__name__ == name and path.startswith(prefix) for name, prefix in UNBOUNDED):
            continue
        if not ({"minimum", "exclusiveMinimum"} & node.keys() and {"maximum", "exclusiveMaximum"} & node.keys()):
            loose.append(path)
    assert not loose, loose
    assert json_schema(m)["properties"]["stamp"]["maximum"] == MAX_STAMP


def _state(**fields):
    base = dict(
        stamp=1.0,
        vessel_id="own",
        kind="otter",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators={"kind": "twin_shaft", "shaft_speed_port": 0.0, "shaft_speed_starboard": 0.0},
    )
    return msgpack.packb({"schema": messages.VesselState.SCHEMA, **base, **fields}, use_bin_type=True)


@pytest.mark.parametrize(
    "field,value",
    [
        ("x", 1e300),
        ("y", -2 * MAX_DISTANCE),
        ("z", 1e8),
        ("psi", 1e6),
        ("u", 1e5),
        ("v", -1e4),
        ("r", 1e9),
        ("phi", -1e4),
    ],
)
def test_a_state_far_away_or_impossibly_fast_is_rejected(field, value):
    with pytest.raises(codec.DecodeError, match=field):
        codec.decode(_state(**{field: value}), messages.VesselState)
    assert codec.decode(_state(**{field: 0.5}), messages.VesselState)


def test_waypoints_and_obstacles_far_away_are_rejected():
    far = np.array([[0.0, 0.0], [MAX_DISTANCE * 10, 0.0]])
    ok = np.array([[0.0, 0.0], [MAX_DISTANCE, -MAX_DISTANCE]])
    goal = messages.Point2(x=0.0, y=0.0)
    assert messages.Mission(stamp=0.0, vessel_id="own", waypoints=ok, goal=goal, acceptance_radius=1.0)
    doc = msgpack.unpackb(
        codec.encode(messages.Mission(stamp=0.0, vessel_id="own", waypoints=ok, goal=goal, acceptance_radius=1.0))
    )
    doc["waypoints"]["data"] = far.astype("<f8").tobytes()
    with pytest.raises(codec.DecodeError, match="beyond"):
        codec.decode(msgpack.packb(doc), messages.Mission)
    with pytest.raises(codec.DecodeError):
        codec.decode(msgpack.packb({**doc, "goal": {"x": 1e12, "y": 0.0}}), messages.Mission)
    with pytest.raises(codec.DecodeError):
        codec.decode(msgpack.packb({**doc, "acceptance_radius": 1e300}), messages.Mission)
    with pytest.raises(pydantic.ValidationError):
        messages.PolygonObstacle(id="a", vertices=far)
    with pytest.raises(pydantic.ValidationError):
        messages.Tick(stamp=0.0, step=0, t=1e11, dt=0.1)
