"""Benchmark worlds by level, shortest collision-free paths, the ``stuck`` outcome and the
batch scores (path ratio, BARN score)."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from shipsim.common.messages import Mission, Point2
from shipsim.deploy.batch import barn_score, score
from shipsim.services.world import generate, paths, scenario
from shipsim.services.world.referee import Referee, StuckRule


# ------------------------------------------------------------------ random worlds, levels


def test_random_worlds_without_a_level_stay_exactly_as_before():
    """The same scenario documents as the generator wrote before levels existed (the digest
    of the parsed document: tomli-w lays the same document out differently than the former
    hand-written writer, whose files had the byte digests 5f01bbca6608237f, 0c6724866af3b1c6,
    0c6c0e73b441f2bd and 670b2714b9ebabc3)."""
    before = {
        (0, 5.0, "onrt"): "b578a9e40266e0ce",
        (7, 5.0, "otter"): "f1cd67019c08ffdc",
        (123, 3.0, "onrt"): "340a765b1dab4403",
        (11, 6.0, "onrt"): "d5ce5ac5761de9f2",
    }
    for (seed, density, kind), digest in before.items():
        doc = tomllib.loads(generate.random_scenario(seed, density, kind))
        assert hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16] == digest


@pytest.mark.parametrize("level", generate.LEVELS)
def test_level_worlds_are_seeded_bounded_free_at_the_ends_blocked_and_passable(level):
    p = generate.levels().world
    assert generate.level_scenario(3, level) == generate.level_scenario(3, level)
    assert generate.level_scenario(3, level) != generate.level_scenario(4, level)
    water = shapely.box(-p.behind, -p.width / 2, p.length + p.behind, p.width / 2)
    for seed in range(3):
        sc = scenario.parse(generate.level_scenario(seed, level, "otter"))
        v = sc.spec.vessels[0]
        assert v.start == [0.0, 0.0] and v.mission.goal == [p.length, 0.0] and v.kind == "otter"
        shapes = dict(zip([oid for oid, _ in sc.obstacles], sc.shapes()))
        banks = {k: s for k, s in shapes.items() if k.startswith(("bank-", "end-"))}
        inner = {k: s for k, s in shapes.items() if k not in banks}
        assert len(banks) == 4 and inner
        assert all(not s.intersects(water.buffer(-1e-3)) for s in banks.values())  # banks bound the water
        assert shapely.union_all(list(banks.values())).buffer(0.5).contains(water.exterior)  # no way out
        assert all(water.contains(s) for s in inner.values())
        for end in (v.start, v.mission.goal):
            assert min(s.distance(Point(end)) for s in shapes.values()) >= p.free_radius - 1e-6
        line = LineString([v.start, v.mission.goal])
        assert any(s.intersects(line) for s in inner.values())  # the direct line is blocked
        clearance = generate.HALF_BEAM + p.path_margin
        length, route = paths.shortest_path(paths.geometries(sc), v.start, v.mission.goal, clearance)
        assert p.length < length < 1.5 * p.length
        assert min(LineString(route).distance(s) for s in shapes.values()) >= clearance - 1e-6


def test_a_trap_is_a_u_shaped_bay_across_the_line_open_toward_the_start():
    for seed in range(5):
        sc = scenario.parse(generate.level_scenario(seed, "trap"))
        bay = next(o for o in sc.spec.obstacles if o.id == "trap-bay")
        (m0, y0), (b0, y1), (b1, y2), (m1, y3) = bay.points
        assert m0 == m1 < b0 == b1 and y0 == y1 < 0 < y2 == y3  # arms from the back wall toward the start
        start, goal = sc.spec.vessels[0].start, sc.spec.vessels[0].mission.goal
        assert start[0] < m0
        # heading for the goal, the vessel enters the bay through its opening and meets the back wall
        shape = dict(sc.obstacles)["trap-bay"]
        first = LineString([start, goal]).intersection(shape)
        assert min(x for x, _ in np.asarray(shapely.get_coordinates(first))) == pytest.approx(
            b0 - bay.thickness / 2, abs=1e-6
        )
        # the bay is closed on its other three sides: from inside it, the way out is back past the mouth
        inside = Point((m0 + b0) / 2, (y0 + y2) / 2)
        for far in ((b0 + 30, inside.y), (inside.x, y0 - 30), (inside.x, y2 + 30)):
            assert LineString([inside, far]).intersects(shape)
        assert not LineString([inside, (m0 - 30, inside.y)]).intersects(shape)


def test_bad_levels_are_refused():
    with pytest.raises(ValueError, match="level must be one of"):
        generate.level_scenario(0, "impossible")
    with pytest.raises(ValueError):
        generate.level_scenario(-1, "easy")


# ------------------------------------------------------------------ shortest paths


@pytest.mark.parametrize("radius, clearance, half", [(5.0, 2.0, 30.0), (10.0, 2.54, 25.0), (1.0, 0.5, 50.0)])
def test_shortest_path_round_one_disc_is_the_tangent_arc_tangent_length(radius, clearance, half):
    rho = radius + clearance
    exact = 2 * math.sqrt(half**2 - rho**2) + rho * (math.pi - 2 * math.acos(rho / half))
    length, route = paths.shortest_path([("circle", 0.0, 0.0, radius)], (-half, 0.0), (half, 0.0), clearance)
    assert exact <= length <= exact * 1.005  # never shorter (circumscribed), 0.5 % at most
    pts = np.asarray(route)
    assert math.isclose(np.hypot(*np.diff(pts, axis=0).T).sum(), length, rel_tol=1e-12)
    assert LineString(route).distance(Point(0, 0)) >= rho - 1e-9  # truly clear of the grown disc
    coarse, _ = paths.shortest_path([("circle", 0.0, 0.0, radius)], (-half, 0.0), (half, 0.0), clearance, quad_segs=2)
    assert coarse >= length  # coarser corners: longer, never shorter
    # a mission ends at the goal's acceptance circle: 3 m short of it on the last, straight leg
    assert paths.mission_length(
        [("circle", 0.0, 0.0, radius)], [(-half, 0.0), (half, 0.0)], 3.0, clearance
    ) == pytest.approx(length - 3.0)


def test_shortest_path_is_straight_in_open_water_and_none_when_walled_in():
    assert paths.shortest_path([], (0, 0), (3, 4), 1.0) == (5.0, [(0.0, 0.0), (3.0, 4.0)])
    ring = Point(0, 0).buffer(20).difference(Point(0, 0).buffer(18))
    assert paths.shortest_path([ring], (0, 0), (50, 0), 0.5)[0] == math.inf
    assert paths.shortest_path([("circle", 0.0, 0.0, 3.0)], (1, 0), (50, 0), 0.5)[0] == math.inf  # start inside


def test_shortest_paths_are_cached_by_geometry_and_clearance():
    sc = scenario.parse(generate.level_scenario(1, "hard"))
    geoms = paths.geometries(sc)
    paths._CACHE.clear()
    a = paths.shortest_path(geoms, (0, 0), (160, 0), 2.54)
    assert len(paths._CACHE) == 1 and paths.shortest_path(geoms, (0, 0), (160, 0), 2.54) == a
    assert len(paths._CACHE) == 1
    b = paths.shortest_path(geoms, (0, 0), (160, 0), 1.0)  # a narrower hull: a new entry, no longer a path
    assert len(paths._CACHE) == 2 and b[0] <= a[0]
    assert paths.world_key(geoms, [(0, 0), (160, 0)], 2.54) != paths.world_key(geoms[:-1], [(0, 0), (160, 0)], 2.54)


def test_the_builtin_scenarios_routes_agree_with_a_fine_polygon_solution():
    """Circles grown analytically give the same route as circles drawn with many vertices."""
    for name in ("scenario1", "scenario2"):
        sc = scenario.load(name)
        v = sc.spec.vessels[0]
        fast = paths.shortest_path(paths.geometries(sc), v.start, v.mission.goal, 2.2)[0]
        fine = paths.shortest_path(sc.shapes(quad_segs=16), v.start, v.mission.goal, 2.2)[0]
        assert fast == pytest.approx(fine, rel=2e-3)


# ------------------------------------------------------------------ stuck

RULE = StuckRule(improvement=5.0, window=60.0)


def _referee(goal=(200.0, 0.0), waypoints=(), rule=RULE, limit=1000.0):
    m = Mission(
        stamp=0.0,
        vessel_id="own",
        waypoints=np.array(waypoints, dtype="<f8").reshape(-1, 2),
        goal=Point2(x=goal[0], y=goal[1]),
        acceptance_radius=3.0,
    )
    return Referee({"own": m}, limit, rule)


def _first_end(ref, positions, dt=0.1, contacts_at=None):
    for k, (x, y) in enumerate(positions):
        call = ref.judge(k * dt, {"own": (x, y)}, [("own", "obstacle w")] if k == contacts_at else [])
        if call.outcome != "running":
            return k, call
    return None, ref.call


def test_a_vessel_orbiting_its_goal_is_stuck_at_a_definite_step():
    t = np.arange(2000) * 0.1
    orbit = np.column_stack([200 + 20 * np.cos(0.2 * t), 20 * np.sin(0.2 * t)])  # 20 m round the goal, 4 m/s
    k, call = _first_end(_referee(), orbit)
    assert (k, call.outcome, call.vessel_id) == (600, "stuck", "own")  # 60 s after the first position
    assert "no 5 m closer to target 1 in 60 s" in call.reason
    assert _first_end(_referee(), orbit)[0] == 600  # deterministic


def test_a_vessel_sitting_in_a_trap_is_stuck_a_window_after_its_last_progress():
    approach = [(k / 16, 0.0) for k in range(800)]  # 0.625 m/s for 80 s (exact in binary), then it stays
    k, call = _first_end(_referee(), approach + [approach[-1]] * 2000)
    # progress = 5 m below the reference: at x = 5, 10, ..., 45 m (k = 80, ..., 720); stuck 60 s later
    assert call.outcome == "stuck" and k == 720 + 600
    assert "best 155.0 m" in call.reason


def test_a_vessel_making_progress_is_never_stuck_and_slower_than_the_rule_is():
    slow_ok = [(0.09 * k * 0.1, 0.0) for k in range(10_000)]  # 5 m in 55.6 s: within 60 s
    assert _first_end(_referee(limit=1e9), slow_ok)[1].outcome == "running"
    too_slow = [(0.08 * k * 0.1, 0.0) for k in range(10_000)]  # 5 m in 62.5 s
    k, call = _first_end(_referee(limit=1e9), too_slow)
    assert call.outcome == "stuck" and k == 600


def test_reaching_a_waypoint_starts_the_window_afresh():
    ref = _referee(goal=(100.0, 0.0), waypoints=[(10.0, 0.0)])
    track = [(0.2 * k, 0.0) for k in range(50)] + [(10.0, 0.0)] * 1000  # reaches x = 7.2 (radius 3) at k = 36
    k, call = _first_end(ref, track)
    assert call.outcome == "stuck" and "target 2" in call.reason and k == 36 + 600


def test_stuck_precedence_and_switch():
    sitting = [(0.0, 0.0)] * 2000
    k, call = _first_end(_referee(), sitting, contacts_at=600)
    assert (k, call.outcome) == (600, "collision")  # a contact in the same step wins
    k, call = _first_end(_referee(limit=60.0), sitting)
    assert (k, call.outcome) == (600, "stuck")  # stuck before timeout
    k, call = _first_end(_referee(rule=StuckRule(enabled=False), limit=100.0), sitting)
    assert (k, call.outcome) == (1000, "timeout")


def _immobile(tmp_path, window: float):
    """A scenario whose Otter cannot move (no thrust): it can only end stuck or time out."""
    text = f"""name = "immobile"
time_limit = 100.0
[stuck]
improvement = 2.0
window = {window}
[[vessels]]
id = "own"
kind = "otter"
start = [0.0, 0.0]
params = {{ k_pos = 1e-12, k_neg = 1e-12 }}
[vessels.mission]
goal = [50.0, 0.0]
"""
    f = tmp_path / "immobile.toml"
    f.write_text(text)
    return f


def test_a_composed_run_that_cannot_move_ends_stuck_at_its_window(tmp_path):
    from shipsim import sim

    f = _immobile(tmp_path, 20.0)
    a = sim.run(str(f), out=tmp_path / "a")
    b = sim.run(str(f), out=tmp_path / "b")
    assert a["outcome"] == b["outcome"] == "stuck" and a["sim_time_s"] == b["sim_time_s"] == 20.0
    assert a["contacts"] == 0
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["outcome"] == "stuck"


@pytest.mark.integration
@pytest.mark.parametrize("compose", [["--compose", "all"], []], ids=["composed", "processes"])
def test_a_stuck_run_exits_1_at_the_step_of_its_window(tmp_path, compose):
    from shipsim.common import codec
    from shipsim.common.mcapfile import read

    f = _immobile(tmp_path, 10.0)
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            str(f),
            *compose,
            "--out",
            str(tmp_path / "runs"),
            "--run-id",
            "r",
            "--no-rrd",
            "--no-report",
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert p.returncode == 1, p.stderr
    s = json.loads((tmp_path / "runs" / "r" / "summary.json").read_text())
    assert s["outcome"] == "stuck" and s["sim_time_s"] == 10.0 and s["contacts"] == 0
    msgs = [codec.decode(m.data) for m in read(tmp_path / "runs" / "r" / "recording.mcap") if "/svc/" not in m.topic]
    verdicts = [m for m in msgs if type(m).__name__ == "Verdict"]
    assert [v.outcome for v in verdicts][-2:] == ["running", "stuck"] and verdicts[-1].step == 100
    assert verdicts[-1].decided_by == "own" and max(m.stamp for m in msgs) == 10.0


def test_a_bad_stuck_table_is_refused_with_its_field(tmp_path):
    f = _immobile(tmp_path, 10.0)
    bad = tmp_path / "bad.toml"
    bad.write_text(f.read_text().replace("window = 10.0", "window = -1.0"))
    with pytest.raises(scenario.ScenarioError) as info:
        scenario.load(bad)
    assert any("stuck.window" in line for line in info.value.problems)


# ------------------------------------------------------------------ batch scores


def test_the_barn_score_follows_perille_et_al():
    ot = 100.0
    assert barn_score(True, 150.0, ot) == 0.5  # faster than 2 OT: clipped at 2 OT
    assert barn_score(True, 400.0, ot) == 0.25
    assert barn_score(True, 2000.0, ot) == 0.125  # slower than 8 OT: clipped at 8 OT
    assert barn_score(False, 150.0, ot) == 0.0
    assert barn_score(True, 150.0, math.inf) is None
    row = score({"outcome": "completed", "sim_time_s": 300.0, "path_length_m": 180.0}, 160.0, 120.0)
    assert row["shortest_path_m"] == 160.0 and row["path_ratio"] == 1.125 and row["barn_score"] == 0.4


def test_a_level_batch_reports_scores_per_run_and_in_the_aggregate(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "batch",
            "--random",
            "2",
            "--level",
            "easy",
            "--vessel",
            "otter",
            "--workers",
            "1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    (batch,) = tmp_path.glob("batch-*")
    doc = json.loads((batch / "batch.json").read_text())
    rows, agg = doc["runs"], doc["aggregate"]
    assert [r["scenario"] for r in rows] == ["easy-0", "easy-1"]
    for r in rows:
        assert {"scenario", "outcome", "contacts", "sim_time_s", "path_length_m"} <= set(r)
        assert r["outcome"] in ("completed", "collision", "timeout", "stuck", "error")
        assert 157.0 < r["shortest_path_m"] < 200.0  # to the goal's 3 m acceptance circle
        assert r["path_ratio"] == pytest.approx(r["path_length_m"] / r["shortest_path_m"], rel=1e-3)
        ot = r["shortest_path_m"] / 1.414
        expect = ot / min(max(r["sim_time_s"], 2 * ot), 8 * ot) if r["outcome"] == "completed" else 0.0
        assert r["barn_score"] == pytest.approx(expect, abs=1e-4)
    assert agg["barn_score"] == pytest.approx(sum(r["barn_score"] for r in rows) / 2, abs=1e-4)
    assert "stuck" in agg and json.loads(p.stdout)["barn_score"] == agg["barn_score"]
    assert (tmp_path / "shortest_paths.json").exists()
    assert "easy-0" in (batch / "batch.csv").read_text().splitlines()[1]


def test_level_options_are_checked(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "shipsim", *args], capture_output=True, text=True, timeout=60)

    p = run("batch", "--level", "easy", "scenario1", "--out", str(tmp_path))
    assert p.returncode == 2 and "--level needs --random" in p.stderr
    p = run("scenario", "random", "--seed", "1", "--level", "trap", "--density", "3", "--out", str(tmp_path / "x"))
    assert p.returncode == 2 and "--density does not apply" in p.stderr and "Traceback" not in p.stderr
    p = run("scenario", "random", "--seed", "1", "--level", "trap", "--out", str(tmp_path / "t.toml"))
    assert p.returncode == 0 and scenario.load(tmp_path / "t.toml").name == "trap-1"
    assert (tmp_path / "t.toml").read_text() == generate.level_scenario(1, "trap")
