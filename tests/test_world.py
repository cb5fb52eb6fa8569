"""Scenarios (files, built-ins, random) and the ground-truth judge."""

from __future__ import annotations

import math
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import LineString

from shipsim.common.messages import CircleObstacle
from shipsim.services.world import generate, paths, scenario
from shipsim.services.world.judge import Judge


def test_scenario1_is_the_papers_first_scenario_and_not_trivial():
    sc = scenario.load("scenario1")
    kinds = Counter(o.kind for o in sc.spec.obstacles)
    assert len(sc.obstacles) >= 5 and len(kinds) >= 3
    v = sc.spec.vessels[0]
    assert v.mission.waypoints == []  # one goal
    line = LineString([v.start, v.mission.goal])
    assert sum(s.intersects(line) for s in sc.shapes()) >= 2
    length, _ = paths.shortest_path(sc.shapes(quad_segs=4), v.start, v.mission.goal, margin=2.0)
    assert length >= 1.05 * math.dist(v.start, v.mission.goal)


def test_scenario2_is_wider_with_six_waypoints_and_many_mixed_obstacles():
    s1, s2 = scenario.load("scenario1"), scenario.load("scenario2")
    assert len(s2.obstacles) >= 15 and len({o.kind for o in s2.spec.obstacles}) >= 4
    assert len(s2.spec.vessels[0].mission.waypoints) == 6
    area = lambda b: (b[1] - b[0]) * (b[3] - b[2])  # noqa: E731
    assert area(s2.bounds()) > 2 * area(s1.bounds())


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_builtin_routes_are_passable_with_room_to_spare(name):
    sc = scenario.load(name)
    v = sc.spec.vessels[0]
    points = [v.start, *v.mission.waypoints, v.mission.goal]
    total, straight = paths.route_ratio(sc.shapes(quad_segs=2), points, margin=4.0)  # > ONRT's beam + 2 m
    assert math.isfinite(total) and total < 1.5 * straight
    for p in points[1:]:  # every waypoint in open water
        assert min(s.distance(__import__("shapely").geometry.Point(p)) for s in sc.shapes()) > 5.0


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_builtins_load_for_both_vessels(name, kind):
    sc = scenario.load(name).with_kind(kind)
    fleet = sc.fleet()
    assert fleet.vessels[0].kind == kind and fleet.vessels[0].lidar.range_max > 0
    assert sc.geometry().obstacles and sc.missions()[0].vessel_id == fleet.vessels[0].vessel_id


def test_every_obstacle_kind_becomes_geometry(tmp_path):
    (tmp_path / "coast.geojson").write_text(
        '{"type": "FeatureCollection", "features": ['
        '{"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[50, -20], [55, 20]]}},'
        '{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[70, 0], [75, 0], [75, 5], [70, 0]]]}}]}'
    )
    text = """
name = "all-kinds"
[[obstacles]]
kind = "circle"
id = "c"
center = [20, 10]
radius = 2
[[obstacles]]
kind = "polygon"
id = "p"
vertices = [[30, -5], [34, -5], [32, -1]]
[[obstacles]]
kind = "rectangle"
id = "r"
center = [40, 0]
length = 10
width = 2
heading_deg = 90
[[obstacles]]
kind = "wall"
id = "w"
points = [[0, -30], [10, -30]]
thickness = 1
[[obstacles]]
kind = "geojson"
id = "coast"
file = "coast.geojson"
thickness = 2
[[vessels]]
id = "v"
kind = "otter"
start = [0, 0]
[vessels.mission]
goal = [90, 0]
"""
    sc = scenario.parse(text, "x.toml", tmp_path)
    g = sc.geometry()
    ids = [o.id for o in g.obstacles]
    assert ids == ["c", "p", "r", "w", "coast-0", "coast-1"]
    assert isinstance(g.obstacles[0], CircleObstacle) and g.obstacles[0].radius == 2
    rect = sc.shapes()[2]
    b = rect.bounds  # heading 90: the length lies east-west
    assert b[2] - b[0] == pytest.approx(2) and b[3] - b[1] == pytest.approx(10)
    wall = sc.shapes()[3]
    assert wall.area == pytest.approx(10 * 1) and sc.shapes()[4].area == pytest.approx(2 * math.hypot(5, 40))


@pytest.mark.parametrize(
    "text, fragments",
    [
        ('name = "x"\n', ["vessels: required field is missing"]),
        (
            'name = "x"\nspeed = 3\n[[vessels]]\nid = "v"\nkind = "otter"\nstart = [0, 0]\n'
            "[vessels.mission]\ngoal = [9, 9]\n",
            ["speed: unknown field"],
        ),
        (
            'name = "x"\n[[obstacles]]\nkind = "blob"\nid = "b"\n'
            '[[vessels]]\nid = "v"\nkind = "otter"\nstart = [0, 0]\n'
            "[vessels.mission]\ngoal = [9, 9]\n",
            ["obstacles.0"],
        ),
        (
            'name = "x"\n[[obstacles]]\nkind = "circle"\nid = "c"\ncenter = [0, 0]\nradius = 3\n[[vessels]]\nid = "v"\n'
            'kind = "otter"\nstart = [0, 0]\n[vessels.mission]\ngoal = [0, 1]\n',
            ["start: the hull", "goal: [0.0, 1.0] lies inside an obstacle"],
        ),
        (
            'name = "x"\n[[obstacles]]\nkind = "polygon"\nid = "bow"\nvertices = [[0, 0], [5, 5], [5, 0], [0, 5]]\n'
            '[[vessels]]\nid = "v"\nkind = "otter"\nstart = [50, 0]\n[vessels.mission]\ngoal = [90, 0]\n',
            ["not a simple polygon"],
        ),
        (
            'name = "x"\n[[obstacles]]\nkind = "geojson"\nid = "g"\nfile = "nope.json"\n[[vessels]]\nid = "v"\n'
            'kind = "otter"\nstart = [50, 0]\n[vessels.mission]\ngoal = [90, 0]\n',
            ["does not exist"],
        ),
        (
            'name = "x"\n[[vessels]]\nid = "v"\nkind = "otter"\nstart = [0, 0]\n[vessels.mission]\ngoal = [9, 9]\n'
            "[vessels.lidar]\nfov_deg = 100\nresolution_deg = 3\n",
            ["whole number"],
        ),
        ("name = [", ["not valid TOML"]),
    ],
)
def test_bad_files_give_one_clear_line_per_problem(text, fragments):
    with pytest.raises(scenario.ScenarioError) as info:
        scenario.parse(text, "bad.toml")
    for fragment in fragments:
        assert any(fragment in line for line in info.value.problems), (fragment, info.value.problems)
    assert all(line.startswith("bad.toml") for line in info.value.problems)


def test_random_scenarios_are_seeded_mixed_and_free_at_start_and_goal():
    a, b = generate.random_scenario(11), generate.random_scenario(11)
    assert a == b and a != generate.random_scenario(12)
    for seed in range(5):
        sc = scenario.parse(generate.random_scenario(seed, density=6.0), f"random-{seed}")
        assert len({o.kind for o in sc.spec.obstacles}) >= 3 and len(sc.obstacles) >= 15
        v = sc.spec.vessels[0]
        from shapely.geometry import Point

        for p in (v.start, v.mission.goal):
            assert min(s.distance(Point(p)) for s in sc.shapes()) >= generate.FREE_RADIUS - 1e-6
    with pytest.raises(ValueError):
        generate.random_scenario(1, density=-1)


def test_scenario_toml_is_written_by_tomli_w_with_numpy_values_made_plain_and_rounded():
    import tomllib

    import numpy as np

    doc = {
        "name": 'q"uote\\',
        "seed": np.int64(7),
        "autonomous": np.bool_(True),
        "area": {"x_min": np.float64(-1.23456)},
        "vessels": [{"id": "a", "start": [np.float32(1.5), 2], "mission": {"goal": (3.0004, 4.0)}}],
    }
    back = tomllib.loads(generate.to_toml(doc))
    assert back == {
        "name": 'q"uote\\',
        "seed": 7,
        "autonomous": True,
        "area": {"x_min": -1.235},
        "vessels": [{"id": "a", "start": [1.5, 2], "mission": {"goal": [3.0, 4.0]}}],
    }
    assert type(back["seed"]) is int and type(back["vessels"][0]["start"][1]) is int


def test_scenario_command_line(tmp_path):
    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "shipsim", "scenario", *args], capture_output=True, text=True, timeout=60
        )

    p = run("list")
    assert p.returncode == 0 and "scenario1" in p.stdout and "scenario2" in p.stdout
    p = run("show", "scenario1")
    assert p.returncode == 0 and scenario.parse(p.stdout).name == "scenario1"
    out = tmp_path / "r.toml"
    p = run("random", "--seed", "4", "--out", str(out))
    assert p.returncode == 0 and scenario.load(out).name == "random-4"
    p = run("validate", str(out))
    assert p.returncode == 0 and p.stdout.startswith("ok: random-4")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n')
    p = run("validate", str(bad))
    assert p.returncode == 2 and str(bad) in p.stderr and "Traceback" not in p.stderr
    p = run("show", "nonexistent")
    assert p.returncode == 2 and "no such scenario" in p.stderr


# --------------------------------------------------------------------------- judge


def _judge(text_obstacles: str):
    text = (
        'name = "j"\n'
        + text_obstacles
        + ('[[vessels]]\nid = "a"\nkind = "onrt"\nstart = [-50, -50]\n[vessels.mission]\ngoal = [-60, -60]\n')
    )
    sc = scenario.parse(text)
    return Judge(sc.geometry(), {"a": (3.147, 0.384), "b": (2.0, 1.08)})


def test_clearance_is_exact_to_circles_and_polygons():
    j = _judge(
        '[[obstacles]]\nkind = "circle"\nid = "c"\ncenter = [20, 0]\nradius = 2.5\n'
        '[[obstacles]]\nkind = "rectangle"\nid = "r"\ncenter = [0, 20]\nlength = 4\nwidth = 4\n'
    )
    a, _ = j.assess({"a": (10.0, 0.0, 0.0)})  # bow at x = 11.5735
    assert a["a"].min_clearance == pytest.approx(20 - 2.5 - 11.5735, abs=1e-9) and a["a"].nearest_id == "c"
    a, _ = j.assess({"a": (0.0, 10.0, 0.0)})  # beam side 0.192 from the centreline, box from y = 18
    assert a["a"].min_clearance == pytest.approx(18 - 10.192, abs=1e-9) and a["a"].nearest_id == "r"


def test_contact_begins_and_ends_once_and_counts():
    j = _judge('[[obstacles]]\nkind = "circle"\nid = "c"\ncenter = [20, 0]\nradius = 2.5\n')
    events = []
    for x in (15.0, 15.9, 16.0, 16.5, 16.2, 15.0, 14.0):
        a, ev = j.assess({"a": (x, 0.0, 0.0)})
        events += [(e.event, e.other_id, round(e.depth, 4)) for e in ev]
        assert a["a"].in_contact == (x + 1.5735 >= 17.5)
    assert events == [("begin", "c", 0.0735), ("end", "c", 0.0)]
    assert j.contact_counts["a"] == 1


def test_vessels_judge_each_other():
    j = _judge("")
    a, ev = j.assess({"a": (0.0, 0.0, 0.0), "b": (0.0, 5.0, 0.0)})
    assert a["a"].nearest_id == "b" and a["a"].min_clearance == pytest.approx(5 - 0.192 - 0.54, abs=1e-9)
    a, ev = j.assess({"a": (0.0, 0.0, 0.0), "b": (0.0, 0.5, 0.0)})
    assert a["a"].in_contact and a["b"].in_contact
    assert {(e.vessel_id, e.other_id, e.other_kind, e.event) for e in ev} == {
        ("a", "b", "vessel", "begin"),
        ("b", "a", "vessel", "begin"),
    }


def _random_obstacles(rng):
    """Convex polygons (rings, counter-clockwise) and circles scattered over 40 m x 40 m."""
    import shapely

    rings = []
    for _ in range(rng.integers(1, 5)):
        pts = rng.uniform(-20, 20, 2) + rng.uniform(-5, 5, (rng.integers(3, 9), 2))
        poly = shapely.convex_hull(shapely.multipoints(pts))
        if poly.geom_type == "Polygon":
            rings.append(np.asarray(shapely.geometry.polygon.orient(poly).exterior.coords)[:-1])
    circles = np.column_stack([rng.uniform(-20, 20, (3, 2)), rng.uniform(0.5, 4, 3)])
    return rings, circles


def test_compiled_clearances_equal_shapely_to_the_last_bit():
    """The judge's compiled distances against shapely's (GEOS) on 2 000 random worlds with
    the hull anywhere, overlapping obstacles included: every distance equal, bit for bit."""
    import shapely
    from shapely.geometry import Point, Polygon

    from shipsim.common.geometry import hull_footprint
    from shipsim.services.world.clearance import clearances

    rng = np.random.default_rng(7)
    overlaps = 0
    for _ in range(2000):
        rings, circ = _random_obstacles(rng)
        hull = hull_footprint(*rng.uniform(-20, 20, 2), rng.uniform(-4, 4), 3.0, 1.0)
        starts = np.concatenate([[0], np.cumsum([len(r) for r in rings])]).astype(np.int64)
        boxes = np.vstack(
            [
                np.array([[r[:, 0].min(), r[:, 1].min(), r[:, 0].max(), r[:, 1].max()] for r in rings]).reshape(-1, 4),
                np.column_stack([circ[:, :2] - circ[:, 2:], circ[:, :2] + circ[:, 2:]]),
            ]
        )
        out = np.empty(len(boxes))
        clearances(hull, np.vstack(rings), starts, boxes, circ, np.inf, out)  # every one measured
        h = shapely.polygons(hull)
        ref = [h.distance(Polygon(r)) for r in rings] + [h.distance(Point(c[0], c[1])) - c[2] for c in circ]
        assert out.tolist() == ref
        overlaps += sum(d <= 0 for d in ref)
    assert overlaps > 100  # contact cases were among them


def test_the_judge_measures_only_what_can_be_nearest_and_agrees_with_measuring_all():
    """Pruned by bounding boxes, the judge's nearest obstacle and clearance are those of the
    full set of distances."""
    from shapely.geometry import Point, Polygon

    from shipsim.common.messages import PolygonObstacle, WorldGeometry

    rng = np.random.default_rng(11)
    for _ in range(300):
        rings, circ = _random_obstacles(rng)
        obs = [PolygonObstacle(id=f"p{i}", vertices=r) for i, r in enumerate(rings)]
        obs += [CircleObstacle(id=f"c{i}", center={"x": c[0], "y": c[1]}, radius=c[2]) for i, c in enumerate(circ)]
        geom = WorldGeometry(stamp=0.0, x_min=-40, x_max=40, y_min=-40, y_max=40, obstacles=obs)
        j = Judge(geom, {"a": (3.0, 1.0)})
        pose = (*rng.uniform(-25, 25, 2), rng.uniform(-4, 4))
        a = j.assess({"a": pose})[0]["a"]
        h = j.footprint("a", *pose)
        dist = {f"p{i}": h.distance(Polygon(r)) for i, r in enumerate(rings)}
        dist |= {f"c{i}": h.distance(Point(c[0], c[1])) - c[2] for i, c in enumerate(circ)}
        nearest = min(dist, key=dist.get)
        assert a.min_clearance == max(0.0, dist[nearest])
        assert a.in_contact == (dist[nearest] <= 0) and set(a.touching) == {k for k, d in dist.items() if d <= 0}
        if not a.in_contact:
            assert a.nearest_id == nearest


def test_alone_in_open_water_is_infinitely_clear():
    j = _judge("")
    a, _ = j.assess({"a": (0.0, 0.0, 0.0)})
    assert math.isinf(a["a"].min_clearance) and not a["a"].in_contact


def test_builtin_scenario_file_paths_are_inside_the_package():
    assert Path(scenario.BUILTIN).is_dir() and set(scenario.builtin_names()) >= {"scenario1", "scenario2"}


def test_an_autonomous_vessel_needs_autonomy_parameters():
    text = 'name = "k"\n[[vessels]]\nid = "big"\nkind = "kvlcc2"\nstart = [0, 0]\n[vessels.mission]\ngoal = [100, 0]\n'
    with pytest.raises(scenario.ScenarioError, match="autonomous = false"):
        scenario.parse(text, "k.toml")
    assert scenario.parse(text.replace('kind = "kvlcc2"', 'kind = "kvlcc2"\nautonomous = false'), "k.toml")
