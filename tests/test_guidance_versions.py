"""Guidance version 2 (the layers beside the paper's: governor, controller, speed limit) and
version 1 (the paper's configuration, and every recording made before version 2)."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from shipsim import sim
from shipsim.common import codec, mcapfile
from shipsim.common.messages import COMPATIBLE, REGISTRY, Guidance
from shipsim.deploy.runstats import RunStats

BASE = dict(
    stamp=1.0,
    seq=3,
    vessel_id="own",
    planner="paper",
    mode="avoid",
    psi=0.1,
    psi_goal=0.2,
    psi_d=0.3,
    active_waypoint=0,
    distance_to_waypoint=50.0,
    r_avoid=11.0,
    bearings=np.array([0.0, -0.1]),
    zones=np.array([0, 1], dtype=np.uint8),
    costs=np.array([1.0, np.inf]),
)


def test_the_papers_configuration_is_encoded_as_version_1_byte_for_byte():
    payload = codec.encode(Guidance(**BASE))
    body = msgpack.unpackb(payload, raw=False)
    assert body["schema"] == "shipsim.Guidance/1"
    assert not {"governor", "controller", "speed_limit", "limit_reason", "free_range"} & set(body)
    # what the version-1 model encoded: the same keys in the same order
    assert list(body) == [
        "schema",
        "stamp",
        "seq",
        "vessel_id",
        "planner",
        "mode",
        "psi",
        "psi_goal",
        "psi_d",
        "active_waypoint",
        "distance_to_waypoint",
        "r_avoid",
        "bearings",
        "zones",
        "costs",
    ]


def test_version_2_carries_the_governors_decision_and_round_trips():
    g = Guidance(
        **BASE, governor=True, controller="smooth", speed_limit=0.4, limit_reason="range_ahead", free_range=2.5
    )
    payload = codec.encode(g)
    assert msgpack.unpackb(payload, raw=False)["schema"] == "shipsim.Guidance/2"
    back = codec.decode(payload, Guidance)
    assert back == g and back.speed_limit == 0.4 and back.limit_reason == "range_ahead"


def test_a_version_1_payload_decodes_with_no_layers_and_version_3_is_refused():
    payload = codec.encode(Guidance(**BASE))
    for g in (codec.decode(payload, Guidance), codec.decode(payload)):
        assert isinstance(g, Guidance) and g.governor is None and g.controller is None and g.speed_limit is None
    assert COMPATIBLE["shipsim.Guidance/1"] is Guidance and "shipsim.Guidance/1" not in REGISTRY
    body = msgpack.unpackb(payload, raw=False)
    body["schema"] = "shipsim.Guidance/3"
    with pytest.raises(codec.DecodeError, match="version 3 is not supported"):
        codec.decode(msgpack.packb(body, use_bin_type=True), Guidance)
    body = msgpack.unpackb(codec.encode(Guidance(**BASE, governor=True, speed_limit=0.4)), raw=False)
    body["speed_limit"] = -1.0  # a limit is a speed >= 0
    with pytest.raises(codec.DecodeError, match="speed_limit"):
        codec.decode(msgpack.packb(body, use_bin_type=True), Guidance)


@pytest.mark.parametrize("governor", [False, True])
def test_recordings_of_either_version_replay_and_summarise(tmp_path, governor):
    """A recording with version-1 guidance (as every recording before version 2) and one with
    version 2: both draw their Rerun view and give the summary of the run from the recording."""
    run_dir = tmp_path / "run"
    summary = sim.run(
        "scenario1", vessel="otter", out=run_dir, governor=governor, controller="paper", max_time=15.0, run_id="v"
    )
    schemas = {m.schema for m in mcapfile.read(run_dir / "recording.mcap") if m.topic.endswith("/guidance")}
    payloads = [m.data for m in mcapfile.read(run_dir / "recording.mcap") if m.topic.endswith("/guidance")]
    versions = {msgpack.unpackb(p, raw=False)["schema"] for p in payloads}
    assert versions == {"shipsim.Guidance/2" if governor else "shipsim.Guidance/1"}, schemas
    stats = RunStats(["own"], ["own"])
    for m in mcapfile.read(run_dir / "recording.mcap"):
        try:
            stats.add(codec.decode(m.data))
        except codec.DecodeError:
            continue
    again = stats.summary(summary["outcome"], 15.0)
    assert again["governor"] is governor and again["controller"] == "paper" and again["planner"] == "paper"
    for k in ("contacts", "sim_time_s", "path_length_m", "command_rate_mean_abs", "governor"):
        assert again[k] == summary[k], k
    paths = sim.draw_views(run_dir, "v", report=False)
    assert paths[0].exists() and paths[0].stat().st_size > 10_000
