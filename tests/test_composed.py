"""Components composed in one process: the same messages as one process per service, byte for
byte; what a component receives; a component that raises; ``--compose`` on the command line."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pydantic
import pytest

from shipsim import sim
from shipsim.common import codec, keys
from shipsim.common.component import Component
from shipsim.common.host import Host
from shipsim.common.mcapfile import read
from shipsim.common.messages import Fleet, Guidance, LidarConfig, VesselInfo
from shipsim.deploy.composed import RunSettings, run_composed


def host_module_registry():
    """The message types the host delivers as built (those without lists or dicts)."""
    from shipsim.common import host as h

    return [m for m, per_subscriber in h._PER_SUBSCRIBER.items() if not per_subscriber]


#: Two Otters whose missions cross: each sees the other's hull, and both are piloted.
CROSSING = """
name = "crossing"
time_limit = 40.0
[[obstacles]]
kind = "circle"
id = "buoy"
center = [40, 0]
radius = 2
[[vessels]]
id = "a"
kind = "otter"
start = [0, 0]
heading_deg = 0
[vessels.mission]
goal = [70, 0]
[[vessels]]
id = "b"
kind = "otter"
start = [30, -25]
heading_deg = 90
[vessels.mission]
goal = [30, 30]
"""

#: An Otter bound 40 m north with two keep targets within AIS range (80 m), clear of its route.
TRAFFIC = """
name = "traffic"
time_limit = 60.0
[stuck]
enabled = false
[[vessels]]
id = "own"
kind = "otter"
start = [0.0, 0.0]
[vessels.mission]
goal = [40.0, 0.0]
[[traffic]]
id = "target1"
kind = "otter"
start = [30.0, 30.0]
heading_deg = 90.0
speed = 1.2
behaviour = "keep"
[[traffic]]
id = "target2"
kind = "onrt"
start = [60.0, -40.0]
heading_deg = 180.0
speed = 1.0
behaviour = "keep"
"""


def per_key(path) -> dict[str, list[bytes]]:
    """Every payload of a recording by key, in order, clock and health keys left out (the
    ticks and StepDones depend on the hosting, nothing else may)."""
    out = defaultdict(list)
    for m in read(path):
        if "/clock/" not in m.topic and "/svc/" not in m.topic:
            out[m.topic].append(m.data)
    return dict(out)


def _out(tmp_path, extra) -> Path:
    return tmp_path / ("processes" + "".join(extra).replace("-", "_"))


def _process_run(tmp_path, scenario, run_id, *extra) -> dict:
    out = _out(tmp_path, extra)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim.cli",
            "run",
            scenario,
            "--out",
            str(out),
            "--run-id",
            run_id,
            "--no-report",
            "--no-rrd",
            *extra,
        ],
        check=False,
        capture_output=True,
        timeout=240,
    )
    return per_key(out / run_id / "recording.mcap")


@pytest.mark.integration
@pytest.mark.timeout(300)
@pytest.mark.parametrize("vessel", ["onrt", "otter"])
def test_compose_all_gives_the_bytes_of_one_process_per_service(tmp_path, vessel):
    processes = _process_run(tmp_path, "scenario1", "same", "--vessel", vessel)
    summary = sim.run("scenario1", vessel=vessel, run_id="same", record=tmp_path / "composed.mcap")
    composed = per_key(tmp_path / "composed.mcap")
    assert summary["outcome"] == "completed"
    assert set(composed) == set(processes)
    for key in composed:  # whole lists: the same messages, the same bytes, nothing after the end
        assert composed[key] == processes[key], key
    states = composed[keys.state("same", "own")]
    assert codec.decode(states[-1]).stamp == pytest.approx(summary["sim_time_s"])
    # the supervisor's statistics (from the recording, deploy/supervisor.py) are the composed run's
    supervised = json.loads((tmp_path / f"processes__vessel{vessel}" / "same" / "summary.json").read_text())
    assert {k: supervised[k] for k in STATISTICS} == {k: summary[k] for k in STATISTICS}


#: Summary fields made of the run's messages (not of its wall time).
STATISTICS = (
    "outcome",
    "waypoints_reached",
    "contacts",
    "min_clearance_m",
    "sim_time_s",
    "path_length_m",
    "mean_abs_heading_error_deg",
    "planner",
    "governor",
    "controller",
    "governor_limited_fraction",
    "command_rate_mean_abs",
)


class _VerdictsOnly:
    """A stand-in for the supervisor's bus: notes what is subscribed."""

    run = "sim"

    def __init__(self):
        self.keys = []

    def subscribe(self, key, message_type, handler, guard=None):
        self.keys.append(key)


def test_the_supervisor_takes_only_verdicts_live_and_its_statistics_from_the_recording(tmp_path):
    from shipsim.deploy.supervisor import Observer

    summary = sim.run("scenario1", vessel="otter", max_time=12.0, record=tmp_path / "r.mcap")
    fleet = sim.load_scenario("scenario1", "otter").fleet()
    bus = _VerdictsOnly()
    obs = Observer(bus, [v.vessel_id for v in fleet.vessels], ["own"], fleet=fleet, live=False)
    assert bus.keys == [keys.verdict("sim")]
    obs.from_recording(tmp_path / "r.mcap")
    got = obs.stats.summary(summary["outcome"], 12.0)
    assert {k: got[k] for k in STATISTICS} == {k: summary[k] for k in STATISTICS}
    assert summary["waypoints_reached"] >= 0 and summary["path_length_m"] > 5.0


@pytest.mark.integration
@pytest.mark.timeout(300)
def test_two_piloted_vessels_give_the_same_bytes_composed_and_as_processes(tmp_path):
    f = tmp_path / "crossing.toml"
    f.write_text(CROSSING)
    processes = _process_run(tmp_path, str(f), "two")
    sim.run(str(f), run_id="two", record=tmp_path / "composed.mcap")
    composed = per_key(tmp_path / "composed.mcap")
    assert keys.scan("two", "a") in composed and keys.scan("two", "b") in composed
    assert composed == processes


@pytest.mark.integration
@pytest.mark.timeout(300)
def test_the_simulator_composed_with_the_autonomy_apart_gives_the_same_bytes(tmp_path):
    """``--compose sim`` (recorder, world, dynamics, LiDAR and clock in one process on Zenoh,
    the autonomy in its own) and ``--compose all --publish`` equal the in-process run."""
    sim.run("scenario1", vessel="otter", run_id="grp", record=tmp_path / "composed.mcap")
    composed = per_key(tmp_path / "composed.mcap")
    assert composed == _process_run(tmp_path, "scenario1", "grp", "--vessel", "otter", "--compose", "sim")
    assert composed == _process_run(tmp_path, "scenario1", "grp", "--vessel", "otter", "--compose", "all", "--publish")


@pytest.mark.integration
@pytest.mark.timeout(300)
def test_traffic_and_ais_give_the_same_bytes_composed_with_the_simulator_and_as_processes(tmp_path):
    """Two keep targets with AIS to the own ship: the traffic service is a lockstep
    participant and an AIS report counts from the step after its stamp, so the hosting
    changes nothing. The process run's summary.json has the traffic, ``time_ratio`` and
    ``time_alone_s`` of the library's run (the route alone is run composed)."""
    f = tmp_path / "traffic.toml"
    f.write_text(TRAFFIC)
    want = sim.run(str(f), run_id="trf", record=tmp_path / "composed.mcap")
    assert want["outcome"] == "completed"
    composed = per_key(tmp_path / "composed.mcap")
    assert keys.ais("trf", "own") in composed and keys.cmd("trf", "target1") in composed
    assert composed == _process_run(tmp_path, str(f), "trf", "--compose", "sim")
    assert composed == _process_run(tmp_path, str(f), "trf")
    got = json.loads((_out(tmp_path, ()) / "trf" / "summary.json").read_text())
    assert got["traffic"] == want["traffic"] == {"target1": "otter keep", "target2": "onrt keep"}
    assert got["sim_time_s"] == want["sim_time_s"] and got["time_alone_s"] == want["time_alone_s"]
    assert got["time_ratio"] == want["time_ratio"] is not None


def test_a_composed_run_twice_is_the_same_run(tmp_path):
    a = sim.run("scenario1", vessel="otter", max_time=20.0, run_id="twice", record=tmp_path / "a.mcap")
    b = sim.run("scenario1", vessel="otter", max_time=20.0, run_id="twice", record=tmp_path / "b.mcap")
    assert per_key(tmp_path / "a.mcap") == per_key(tmp_path / "b.mcap")
    drop = {"wall_time_s", "real_time_factor"}
    assert {k: v for k, v in a.items() if k not in drop} == {k: v for k, v in b.items() if k not in drop}
    assert a["outcome"] == "timeout" and a["sim_time_s"] == 20.0


def test_the_paper_scenarios_end_as_before_composed():
    """The outcomes and end times of the paper's algorithm as published (no governor, the
    paper's PID; docs/autonomy/index.md)."""
    got = {
        (v, s): sim.run(s, vessel=v, governor=False, controller="paper")["sim_time_s"]
        for v in ("onrt", "otter")
        for s in ("scenario1",)
    }
    assert got == {("onrt", "scenario1"): 113.8, ("otter", "scenario1"): 88.7}


class _Probe(Component):
    """Subscribes to one key and keeps what it receives."""

    def __init__(self, name: str, key: str, typ) -> None:
        self.name, self.key, self.typ, self.got = name, key, typ, []

    def start(self, io) -> None:
        io.subscribe(self.key, self.typ, lambda k, m: self.got.append(m))


class _Talker(Component):
    name = "talker"

    def start(self, io) -> None:
        self.io = io


def _fleet() -> Fleet:
    info = VesselInfo(
        vessel_id="own",
        kind="otter",
        length=2.0,
        beam=1.08,
        x=0.0,
        y=0.0,
        psi=0.0,
        u=0.0,
        autonomous=True,
        lidar=LidarConfig(),
    )
    return Fleet(stamp=0.0, scenario="s", seed=1, vessels=[info])


def test_a_component_receives_what_the_wire_gives_and_nobody_can_change_it():
    host = Host("w")
    a = _Probe("a", keys.guidance("w", "own"), Guidance)
    b = _Probe("b", keys.guidance("w", "own"), Guidance)
    fa = _Probe("fa", keys.fleet("w"), Fleet)
    fb = _Probe("fb", keys.fleet("w"), Fleet)
    talker = _Talker()
    for c in (a, b, fa, fb, talker):
        host.add(c)
    zones = np.array([0, 1, 2], dtype=np.int64)  # the model keeps uint8; a float64 array of its own
    g = Guidance(
        stamp=1.0,
        vessel_id="own",
        planner="paper",
        mode="goal",
        psi=0.0,
        psi_goal=0.0,
        psi_d=0.0,
        active_waypoint=0,
        distance_to_waypoint=1.0,
        r_avoid=5.0,
        bearings=np.array([0.1, 0.0, -0.1]),
        zones=zones.astype(np.uint8),
        costs=np.array([1.0, np.inf, 2.0]),
    )
    talker.io.publisher(keys.guidance("w", "own"), Guidance).put(g)
    talker.io.publisher(keys.fleet("w"), Fleet).put(_fleet())
    host.finish(0)  # deliver what is queued, then stop
    host.status = None
    while host._local:
        host._call(host._local.popleft())
    host.close()
    wire = codec.decode(codec.encode(g))
    got = a.got[0]
    assert got == wire and got.bearings.dtype == wire.bearings.dtype and got.zones.dtype == np.uint8
    assert not got.bearings.flags.writeable and not got.costs.flags.writeable
    with pytest.raises(ValueError):
        got.costs[0] = 0.0  # read-only: no subscriber can change what another receives
    with pytest.raises(pydantic.ValidationError):
        got.mode = "avoid"  # frozen
    fa.got[0].vessels.clear()  # a list: each subscriber has its own
    assert len(fb.got[0].vessels) == 1
    assert b.got[0] == wire


def test_the_autonomy_receives_only_what_it_declared(tmp_path):
    """Composed with the whole simulator, the autonomy's subscriptions are its own vessel's
    state and scan and the ticks; it queries its mission; nothing of the world reaches it."""
    from shipsim.services.world import scenario as sc

    settings = RunSettings(scenario=sc.load("scenario1").with_kind("otter"), max_time=5.0)
    seen: dict[str, set] = {}
    from shipsim.common import host as host_module

    original = host_module.Host._call

    def spy(self, item):
        sub, key, arg = item
        if sub.io.service == "autonomy":
            seen.setdefault(sub.key, set()).add(key)
        return original(self, item)

    host_module.Host._call = spy
    try:
        result = run_composed(settings, "iso")
    finally:
        host_module.Host._call = original
    assert result.summary["outcome"] == "timeout"
    delivered = set().union(*seen.values())
    assert {keys.state("iso", "own"), keys.scan("iso", "own"), keys.tick("iso")} <= delivered
    assert not [
        k
        for k in delivered
        if "/world/" in k or "/clearance" in k or "/contact" in k or "/vessel/" in k and k.split("/")[3] != "own"
    ]
    assert delivered <= {keys.state("iso", "own"), keys.scan("iso", "own"), keys.tick("iso")} | {
        k for k in delivered if k.endswith("/alive")
    }


def test_with_traffic_the_autonomy_receives_its_own_ais_and_no_other_vessel_s_state():
    """Its own state, scan, mission and AIS: the targets reach it as AIS reports on
    its own key and as hulls in its scan, never through their states."""
    from shipsim.services.world import scenario as sc

    settings = RunSettings(scenario=sc.load("imazu05").with_kind("otter"), max_time=3.0)
    seen: set = set()
    from shipsim.common import host as host_module

    original = host_module.Host._call

    def spy(self, item):
        sub, key, arg = item
        if sub.io.service == "autonomy":
            seen.add(key)
        return original(self, item)

    host_module.Host._call = spy
    try:
        result = run_composed(settings, "iso")
    finally:
        host_module.Host._call = original
    assert result.summary["outcome"] == "timeout"
    own = {keys.state("iso", "own"), keys.scan("iso", "own"), keys.ais("iso", "own"), keys.tick("iso")}
    assert own <= seen
    assert seen <= own | {k for k in seen if k.endswith("/alive")}


def test_a_component_that_raises_ends_the_composed_run_naming_it(monkeypatch):
    from shipsim.services.lidar.component import LidarService
    from shipsim.services.world import scenario as sc

    def broken(self, states, vids=None):
        raise RuntimeError("raycaster broke")

    monkeypatch.setattr(LidarService, "scan_all", broken)
    result = run_composed(RunSettings(scenario=sc.load("scenario1")), "boom")
    assert result.status == 3 and result.summary["outcome"] == "error"
    assert "lidar" in result.error and "raycaster broke" in result.error


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--compose", "bogus"], "unknown service 'bogus'"),
        (["--compose", "world,dynamics", "--compose", "world"], "world is in two groups"),
        (["--compose", "viewer"], "viewer runs as its own process only"),
        (["--publish"], "--publish goes with --compose all"),
    ],
)
def test_bad_compose_is_exit_2_with_one_line(tmp_path, argv, message):
    p = subprocess.run(
        [sys.executable, "-m", "shipsim.cli", "run", "scenario1", "--out", str(tmp_path), *argv],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]


def _same_in_every_way(a, b) -> bool:
    """Equal values, and equal array dtypes, shapes and writability, field by field."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and a.flags.writeable == b.flags.writeable
            and np.array_equal(a, b)
        )
    if isinstance(a, pydantic.BaseModel):
        return type(a) is type(b) and all(
            _same_in_every_way(getattr(a, f), getattr(b, f)) for f in type(a).model_fields
        )
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same_in_every_way, a, b))
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("model", sorted(host_module_registry(), key=lambda m: m.SCHEMA), ids=lambda m: m.SCHEMA)
def test_a_message_delivered_as_it_was_built_is_what_its_decode_gives(model):
    """The host hands a message that cannot be changed in place to the components of its own
    process as built, without decoding its bytes: that is only right if the built message is
    its own decode in every respect (values, types, dtypes, read-only arrays)."""
    from hypothesis import given, settings

    from strategies import model_strategy

    @settings(max_examples=40, deadline=None)
    @given(model_strategy(model))
    def check(msg):
        assert _same_in_every_way(msg, codec.decode(codec.encode(msg), model))

    check()


def test_health_answers_with_details_that_are_not_finite():
    """The world's minimum clearance is +inf until something is near: its health must still
    answer (a clock that asks a silent participant names it frozen)."""
    host = Host("h")
    io = host.add(_Talker())
    io.set_details(lambda: {"own.min_clearance": float("inf"), "n": 3})
    got = io.query(keys.health("h", "talker"), None)
    host.close()
    assert got and got[0].details == {"own.min_clearance": "inf", "n": 3}


def test_a_composed_run_stops_when_asked_mid_run():
    """``stop`` set while the run is busy (a composed lockstep run always is) ends it at
    once, as ``stopped``, not at the time limit."""
    import threading

    from shipsim import sim
    from shipsim.common import keys
    from shipsim.common.component import Component
    from shipsim.common.messages import VesselState

    stop = threading.Event()

    class StopAt(Component):
        name = "stopper"

        def start(self, io) -> None:
            io.subscribe(keys.state(io.run, "own"), VesselState, lambda k, m: m.stamp >= 2.0 and stop.set())

    summary = sim.run("scenario1", vessel="otter", stop=stop, components=[StopAt()])
    assert summary["outcome"] == "stopped" and summary["sim_time_s"] < 3.0
