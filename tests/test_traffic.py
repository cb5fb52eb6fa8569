"""Traffic: target ships that keep course and speed or follow a route, AIS reports,
Imazu's cases scaled to the own ship, the keep planner, and bad traffic input. Composed runs
(``shipsim.sim.run``): the transport is not what is tested here."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from helpers.missions import MissionServer
from shipsim import sim
from shipsim.common import codec, keys, vessels
from shipsim.common.component import Component
from shipsim.common.messages import AisReport, Contact, VesselState
from shipsim.deploy.registry import SIM_GROUP, parse_groups
from shipsim.services.world import ais, imazu
from shipsim.services.world import scenario as sc


class Watch(Component):
    """Collects the states, AIS reports and contact events of the given vessels."""

    name = "watch"

    def __init__(self, vids) -> None:
        self.vids = list(vids)
        self.states: dict[str, list[VesselState]] = {v: [] for v in self.vids}
        self.ais: dict[str, list[AisReport]] = {v: [] for v in self.vids}
        self.contacts: list[Contact] = []

    def start(self, io) -> None:
        for vid in self.vids:
            io.subscribe(keys.state(io.run, vid), VesselState, lambda k, m: self.states[m.vessel_id].append(m))
            io.subscribe(keys.ais(io.run, vid), AisReport, lambda k, m: self.ais[m.vessel_id].append(m))
            io.subscribe(keys.contact(io.run, vid), Contact, lambda k, m: self.contacts.append(m))


def world(traffic: str, own_goal=(300.0, 0.0), time_limit=60.0, ais_table="") -> sc.Scenario:
    """A scenario of open water: an own ship going north and the targets given (TOML)."""
    text = f"""
name = "traffic"
time_limit = {time_limit}
[stuck]
enabled = false
{ais_table}
[[vessels]]
id = "own"
kind = "otter"
start = [0.0, 0.0]
speed = 1.4
[vessels.mission]
goal = [{own_goal[0]}, {own_goal[1]}]
{traffic}
"""
    return sc.parse(text, "traffic")


def target(vid: str, kind: str, start, heading_deg: float, speed: float, behaviour: str = "keep") -> str:
    """One ``[[traffic]]`` entry (TOML)."""
    return f"""
[[traffic]]
id = "{vid}"
kind = "{kind}"
start = [{float(start[0])}, {float(start[1])}]
heading_deg = {heading_deg}
speed = {speed}
behaviour = "{behaviour}"
"""


@pytest.mark.parametrize("kind, speed", [("onrt", 1.0), ("otter", 1.2), ("kvlcc2", 1.179)])
def test_a_keep_target_holds_its_course_and_speed(kind, speed):
    s = world(target("target1", kind, (0, 150), 135.0, speed))
    w = Watch(["target1"])
    out = sim.run(s, components=[w], max_time=40.0)
    assert out["outcome"] == "timeout" and out["contacts"] == 0
    st = w.states["target1"]
    psi = np.array([m.psi for m in st])
    u = np.array([m.u for m in st])
    assert np.max(np.abs(np.degrees(psi - math.radians(135.0)))) < 1.0
    assert np.max(np.abs(u - speed)) < 0.02 * speed  # from the first step on: started at speed
    travelled = math.dist((st[0].x, st[0].y), (st[-1].x, st[-1].y))
    assert travelled == pytest.approx(speed * 40.0, rel=0.03)


def test_a_route_target_reaches_its_waypoints_and_holds_the_last_leg():
    wps = [[40.0, 60.0], [80.0, 60.0], [80.0, 20.0]]
    s = world(
        f"""
[[traffic]]
id = "target1"
kind = "otter"
start = [0.0, 60.0]
heading_deg = 0.0
speed = 1.2
behaviour = "route"
waypoints = {wps}
acceptance_radius = 3.0
""",
        time_limit=160.0,
    )
    w = Watch(["target1"])
    out = sim.run(s, components=[w], max_time=150.0)
    assert out["outcome"] == "timeout"
    pts = np.array([(m.x, m.y) for m in w.states["target1"]])
    for wp in wps:  # each within its acceptance radius, in order
        assert np.min(np.hypot(*(pts - wp).T)) < 3.0
    first = [int(np.argmax(np.hypot(*(pts - wp).T) < 3.0)) for wp in wps]
    assert first == sorted(first)
    last = w.states["target1"][-1]
    assert math.degrees(last.psi) == pytest.approx(-90.0, abs=10.0)  # west, the last leg's course


def test_a_contact_between_targets_is_an_event_not_the_end_of_the_run():
    s = world(target("target1", "otter", (50, 80), 90.0, 1.0) + target("target2", "otter", (50, 120), 270.0, 1.0))
    w = Watch(["own", "target1", "target2"])
    out = sim.run(s, components=[w], max_time=30.0)
    assert out["outcome"] == "timeout" and out["sim_time_s"] == 30.0  # the run went on
    assert out["contacts"] == 0 and out["target_contacts"] == 1
    begins = [c for c in w.contacts if c.event == "begin"]
    assert {c.vessel_id for c in begins} == {"target1", "target2"}
    assert out["min_clearance_m"] > 10  # the own ship's, not the targets'


def test_ais_intervals_follow_class_a_by_speed_froude_scaled():
    ref = ais.parameters()["reference_length"]
    kn = ais.parameters()["knot"]
    L = 4.0
    f = math.sqrt(ref / L)
    # full-scale 10, 18 and 30 knots: 10 s, 6 s and 2 s (ITU-R M.1371-5 Annex 1 Table 1), in model time
    for knots, full in ((10.0, 10.0), (18.0, 6.0), (30.0, 2.0)):
        assert ais.interval(knots * kn / f, 0.0, L) == pytest.approx(full / f)
    turning = 2 * ais.parameters()["course_change_rate"] * f
    assert ais.interval(10.0 * kn / f, turning, L) == pytest.approx(3.333 / f)
    assert ais.interval(10.0 * kn / f, 0.0, 4 * L) == pytest.approx(2 * 10.0 / f)  # sqrt(L) scaling


def test_the_world_sends_ais_at_the_intervals_and_noise_within_range():
    s = world(
        target("target1", "onrt", (40, 40), 180.0, 1.146) + target("far", "onrt", (0, 500), 0.0, 1.146),
        ais_table="[ais]\nrange = 200.0\nposition_noise_std = 0.5",
    )
    w = Watch(["own"])
    sim.run(s, components=[w], max_time=20.0)
    reps = [r for r in w.ais["own"] if r.source_id == "target1"]
    assert not [r for r in w.ais["own"] if r.source_id == "far"]  # beyond the AIS range
    stamps = np.array([r.stamp for r in reps])
    want = ais.interval(1.146, 0.0, vessels.get("onrt").length)
    gaps = np.diff(stamps)
    assert np.all(gaps >= want - 1e-9) and np.all(gaps <= want + 0.1 + 1e-9)  # the next step at or after due
    assert reps[0].length == vessels.get("onrt").length and reps[0].sog == pytest.approx(1.146, abs=0.01)
    assert abs(math.degrees(reps[0].cog)) == pytest.approx(180.0, abs=1.0)
    errs = [r.x - (40.0 - 1.146 * r.stamp) for r in reps]
    assert 0.1 < np.std(errs) < 1.5  # the position noise (0.5 m)


def test_a_malformed_ais_payload_is_rejected_with_one_line():
    good = AisReport(
        stamp=1.0, vessel_id="own", source_id="t", x=1.0, y=2.0, sog=1.0, cog=0.1, heading=0.1, length=3.0, beam=1.0
    )
    assert codec.decode(codec.encode(good), AisReport) == good
    body = codec.encode(good).replace(b"\xa3sog", b"\xa3SOG")
    for bad in (b"\x93\x01\x02", body, codec.encode(good)[:-3]):
        with pytest.raises(codec.DecodeError) as exc:
            codec.decode(bad, AisReport)
        assert "\n" not in exc.value.reason


@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_the_imazu_cases_load_scaled_to_the_own_ship(kind):
    L = vessels.get(kind).length
    V = imazu.cruise_speed(kind)
    d = imazu.start_lengths() * L
    for name in imazu.names():
        s = sc.load(name).with_kind(kind)
        own = s.spec.vessels[0]
        assert own.kind == kind and own.mission.goal[0] == pytest.approx(2 * d, abs=1e-3)
        n = len(imazu.table()["cases"][str(int(name[5:]))]["targets"])
        assert len(s.spec.traffic) == n and all(t.kind == kind and t.behaviour == "keep" for t in s.spec.traffic)
        for t in s.spec.traffic:  # every target heads for the CPA point and gets there about when the own ship does
            to_cpa = (d - t.start[0], -t.start[1])
            h = math.radians(t.heading_deg)
            assert abs(math.atan2(to_cpa[1], to_cpa[0]) - h) % (2 * math.pi) < 0.02 or math.hypot(*to_cpa) < 1e-6
            assert math.hypot(*to_cpa) / t.speed == pytest.approx(d / V, rel=0.03)
    one = sc.load("imazu01").with_kind(kind).spec.traffic[0]
    assert one.start == pytest.approx([2 * d, 0.0], abs=1e-3) and one.speed == pytest.approx(
        V
    )  # head-on, the same Froude number


def test_imazu_seeded_variants_are_reproducible_and_within_their_bounds(tmp_path):
    jit = imazu.table()["jitter"]
    a, b = imazu.text(7, "otter", 3), imazu.text(7, "otter", 3)
    assert a == b and a != imazu.text(7, "otter", 4)
    base = sc.load("imazu07").with_kind("otter").spec.traffic
    var = sc.parse(a, "v").spec.traffic
    for t0, t1 in zip(base, var):
        assert abs(t1.speed / t0.speed - 1) <= jit["speed_ratio"] + 1e-9
        assert abs(t1.heading_deg - t0.heading_deg) <= jit["bearing_deg"] + 1e-9
    out = tmp_path / "v.toml"
    cmd = [sys.executable, "-m", "shipsim", "scenario", "random", "--imazu", "7", "--seed", "3"]
    assert subprocess.run([*cmd, "--vessel", "otter", "--out", str(out)], capture_output=True).returncode == 0
    assert out.read_text() == a
    bad = subprocess.run([*cmd[:-2], "--imazu", "23", "--seed", "1", "--out", str(out)], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == ["--imazu: no case 23 (1 .. 22)"]


def test_compose_sim_puts_the_traffic_with_the_simulator():
    assert "traffic" in SIM_GROUP and "autonomy" not in SIM_GROUP
    assert parse_groups(["sim"]) == [SIM_GROUP]
    from shipsim.deploy.supervisor import RunOptions, plan

    services = plan(RunOptions(scenario="imazu01", autonomous=("own",), traffic=True))
    clock_args = services["clock"][1]
    assert "traffic" in services and clock_args[clock_args.index("traffic") - 1] == "--participant"


def test_bad_traffic_gives_exit_2_with_one_line_per_problem(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(
        """
name = "bad"
[[obstacles]]
kind = "circle"
id = "rock"
center = [50.0, 0.0]
radius = 5.0
[[vessels]]
id = "own"
kind = "onrt"
start = [0.0, 0.0]
[vessels.mission]
goal = [100.0, 0.0]
[[traffic]]
id = "target1"
kind = "otter"
start = [50.0, 0.0]
speed = 1.0
behaviour = "keep"
[[traffic]]
id = "target2"
kind = "otter"
start = [20.0, 20.0]
speed = 1.0
behaviour = "route"
"""
    )
    r = subprocess.run(
        [sys.executable, "-m", "shipsim", "scenario", "validate", str(f)], capture_output=True, text=True
    )
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"{f}: traffic[0] (target1).start: the hull at [50.0, 0.0] touches an obstacle",
        f"{f}: traffic[1] (target2).waypoints: a route target needs at least one waypoint",
    ]
    f.write_text(
        f.read_text()
        .replace('"route"', '"drift"')
        .replace('kind = "otter"\nstart = [50', 'kind = "frigate"\nstart = [50')
    )
    r = subprocess.run(
        [sys.executable, "-m", "shipsim", "run", str(f), "--compose", "all"], capture_output=True, text=True
    )
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 2
    assert "traffic.0.kind" in lines[0] and "frigate" in lines[0]
    assert "traffic.1.behaviour" in lines[1] and "'keep', 'route' or 'autonomy'" in lines[1]


def test_the_keep_planner_runs_into_the_head_on_target():
    """The control case: no avoidance, so in Imazu case 1 the own ship meets the target bow
    to bow; the paper planner (which sees the target as an obstacle in its scan) is reported
    beside it in docs/traffic.md. The case compressed to a 20 L start distance (a short run)."""
    out = sim.run(imazu.scenario(1, "otter", start=20.0), vessel="otter", planner="keep")
    assert out["planner"] == "keep" and out["governor"] is False
    assert out["outcome"] == "collision" and out["contacts"] == 1


def _scan_of(tgt, x=0.0, y=0.0, psi=0.0, n=360):
    """A scan from (x, y, psi) seeing only the centre of ``tgt`` (one ray), m."""
    from shipsim.services.autonomy import moving as mv  # noqa: F401

    bearings = np.radians(np.arange(n) * -1.0 + 180.0)
    ranges = np.full(n, np.inf)
    b = math.atan2(tgt.y - y, tgt.x - x) - psi
    k = int(np.argmin(np.abs((bearings - b + np.pi) % (2 * np.pi) - np.pi)))
    ranges[k] = math.hypot(tgt.x - x, tgt.y - y) - tgt.beam / 2
    return ranges, bearings, k


def test_the_governor_does_not_stop_for_a_ship_that_stopping_does_not_avoid():
    from shipsim.services.autonomy import moving as mv

    head_on = mv.Target(15.0, 0.0, -1.4, 0.0, math.pi, 2.0, 1.08)  # coming straight at us
    ranges, bearings, k = _scan_of(head_on)
    judged, ignored = mv.governor_scan(ranges, bearings, 0.0, 0.0, 0.0, 2.0, 1.4, [head_on])
    assert ignored == [0] and np.isinf(judged[k])  # a stop would be a standstill in its path
    crossing = mv.Target(10.0, 8.0, 0.0, -1.4, -math.pi / 2, 2.0, 1.08)  # crossing 10 m ahead, right to left
    ranges, bearings, k = _scan_of(crossing)
    judged, ignored = mv.governor_scan(ranges, bearings, 0.0, 0.0, 0.0, 2.0, 1.4, [crossing])
    assert ignored == [] and judged[k] == ranges[k]  # it passes ahead of a stopped ship: slowing helps
    late = mv.Target(3.5, 10.0, 0.0, -1.4, -math.pi / 2, 2.0, 1.08)  # we would meet it at 0.49 m/s; stopped: 3.5 m
    ranges, bearings, k = _scan_of(late)
    assert mv.governor_scan(ranges, bearings, 0.0, 0.0, 0.0, 2.0, 1.4, [late], surge=0.49)[1] == []  # slowing helps
    assert mv.governor_scan(ranges, bearings, 0.0, 0.0, 0.0, 2.0, 1.4, [late], surge=0.0)[1] == [0]
    buoy = mv.Target(15.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.08)  # not moving: an obstacle like any other
    ranges, bearings, k = _scan_of(buoy)
    assert mv.governor_scan(ranges, bearings, 0.0, 0.0, 0.0, 2.0, 1.4, [buoy])[1] == []


def test_the_stuck_window_pauses_while_a_target_is_near():
    from shipsim.services.world.referee import Stuck, StuckRule

    s = Stuck(StuckRule(improvement=5.0, window=10.0))
    assert not s.update(0.0, 0, 50.0)
    for t in range(1, 30):  # no progress for 29 s, but in an encounter from 5 s to 25 s
        stuck = s.update(float(t), 0, 50.0, paused=5 <= t <= 25)
        assert stuck == (t >= 35) if t > 25 else not stuck
    assert not s.update(34.0, 0, 50.0) and s.update(35.0, 0, 50.0)  # 10 s after the encounter ended


def test_a_malformed_ais_payload_on_the_autonomy_s_key_is_rejected_and_counted():
    from shipsim.common.host import Host
    from shipsim.services.autonomy.component import Autonomy

    host = Host("fz", None, strict=True)
    try:
        host.add(MissionServer())
        io = host.add(Autonomy(["own"]))
        (sub,) = [s for s in host._subs if s.key == keys.ais("fz", "own")]
        good = AisReport(
            stamp=1.0, vessel_id="own", source_id="t", x=1.0, y=2.0, sog=1.0, cog=0.1, heading=0.1, length=3.0, beam=1.0
        )
        other = good.model_copy(update={"vessel_id": "target1"})  # valid, but not this vessel's
        before = io.counters.rejected
        assert io._validate(sub, sub.key, codec.encode(good)) == good
        for bad in (b"\x93\x01\x02", codec.encode(good)[:-3], codec.encode(other)):
            assert io._validate(sub, sub.key, bad) is None
        assert io.counters.rejected - before == 3
    finally:
        host.close()


def test_an_autonomy_target_is_piloted_but_its_mission_does_not_decide_the_run():
    s = world(
        """
[[traffic]]
id = "target1"
kind = "otter"
start = [0.0, 60.0]
heading_deg = 90.0
speed = 1.4
behaviour = "autonomy"
[traffic.mission]
goal = [0.0, 400.0]
""",
        own_goal=(40.0, 0.0),
    )
    w = Watch(["own", "target1"])
    out = sim.run(s, components=[w])
    assert out["outcome"] == "completed"  # the own ship's mission; the target's (far away) is not done
    assert out["vessel"] == "otter" and out["waypoints_total"] == 1
    assert out["traffic"] == {"target1": "otter autonomy"}
    assert out["time_ratio"] == 1.0 and out["time_alone_s"] == out["sim_time_s"]  # the target never came near
    t = w.states["target1"]
    assert t[-1].y - t[0].y > 0.8 * 1.4 * out["sim_time_s"]  # piloted toward its goal at about cruise speed


def test_the_view_draws_the_targets_as_vessels(tmp_path):
    """The recording of a run with a keep target fed to the live view's Scene: the target is
    one of its vessels, drawn with its track like the own ship."""
    import rerun as rr

    from shipsim.services.viewer.replay import recorded_messages
    from shipsim.services.viewer.scene import Scene

    s = world(
        target("target1", "onrt", (0, 80), 90.0, 1.0),
        own_goal=(30.0, 0.0),
    )
    sim.run(s, record=tmp_path / "r.mcap", time_ratio=False)
    scene = Scene(rr.RecordingStream("shipsim-test", recording_id="traffic-view"))
    for msg in recorded_messages(tmp_path / "r.mcap"):
        scene.handle(msg)
    assert set(scene.vessels) == {"own", "target1"}
    drawn = scene.vessels["target1"]
    assert drawn.state is not None and drawn.state.kind == "onrt" and drawn.state.y > 80.0


def test_an_own_ship_under_way_starts_with_the_shaft_that_holds_its_speed():
    """``under_way``: the shaft at the speed that holds the start speed (as a target's), so the
    Otter does not lose speed while its pilot spins the shaft up; the default is the paper's
    start (shaft at rest) and leaves the fleet's payload as it was."""
    from shipsim.common.codec import encode
    from shipsim.services.dynamics.component import vessels_from_fleet

    lows = {}
    for flag in (False, True):
        s = world("", time_limit=5.0)
        s.spec.vessels[0].under_way = flag
        fleet = s.fleet()
        assert ("under_way" in fleet.vessels[0].model_dump()) is flag
        assert (b"under_way" in encode(fleet)) is flag
        own = vessels_from_fleet(fleet)["own"]
        assert (min(own.state()[f] for f in own.fields) > 0.0) is flag
        w = Watch(["own"])
        sim.run(s, components=[w], planner="keep", max_time=5.0)
        lows[flag] = min(m.u for m in w.states["own"]) / 1.4
    assert lows[True] > 0.98 and lows[False] < 0.95
