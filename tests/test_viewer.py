"""The Rerun view: its geometry, its entities read back from the .rrd, its sinks."""

from __future__ import annotations

import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections import Counter

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from shipsim.common.geometry import hull_outline
from shipsim.common.messages import (
    Clearance,
    Fleet,
    Guidance,
    LidarConfig,
    LidarScan,
    Mission,
    Point2,
    PolygonObstacle,
    TwinShaft,
    VesselInfo,
    VesselState,
    WorldGeometry,
)
from shipsim.services.viewer import draw
from shipsim.services.viewer import scene as scene_module
from shipsim.services.viewer.scene import Scene


# --------------------------------------------------------------------------- pure geometry


def _volume(verts: np.ndarray, tris: np.ndarray) -> float:
    """Signed volume of a closed triangle mesh (divergence theorem)."""
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_map_axes_put_north_up_and_east_right():
    north, east = draw.to_map([[10.0, 0.0]])[0], draw.to_map([[0.0, 10.0]])[0]
    assert north[1] < 0 and north[0] == 0  # 2-D views have y down: north is up on screen
    assert east[0] > 0 and east[1] == 0
    v = draw.heading_vector_map(math.pi / 2, 2.0)  # heading east
    assert np.allclose(v, [2.0, 0.0])


def test_polar_view_has_the_bow_up_and_starboard_right():
    p = draw.polar_points([0.0, math.pi / 2, -math.pi / 2], [5.0, 5.0, 5.0])
    assert np.allclose(p, [[0, -5], [5, 0], [-5, 0]], atol=1e-12)
    fan = draw.fan(np.array([1.0, 2.0]), np.array([[3.0, 4.0], [5.0, 6.0]]))  # rays as one zig-zag strip
    assert np.array_equal(fan, [[1, 2], [3, 4], [1, 2], [5, 6]])


def test_extruded_concave_wall_is_a_closed_solid_of_the_right_volume():
    ell = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)  # an L, area 6
    verts, tris = draw.prism(ell, 0.0, 1.5)
    assert abs(_volume(verts, tris) - 6.0 * 1.5) < 1e-9  # positive: faces wound outward
    length, beam = 3.147, 0.384
    verts, tris = draw.hull_body(length, beam)
    o = hull_outline(length, beam)
    area = 0.5 * abs(np.dot(o[:, 0], np.roll(o[:, 1], -1)) - np.dot(o[:, 1], np.roll(o[:, 0], -1)))
    assert abs(_volume(verts, tris) - area * draw.FREEBOARD_FRACTION * beam) < 1e-9


@pytest.mark.parametrize(
    "outline",
    [
        [[0.0, 0.0], [1.0, 1.0]],
        [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]],
        [[0.0, 0.0]] * 5,
        [[0, 0], [1, 1], [1, 0], [0, 1]],
        [[0.0, 0.0], [1e7, 0.0], [1e7, 5e-324]],
    ],
    ids=["two points", "collinear", "one point", "bow tie", "sliver"],
)
def test_an_outline_that_bounds_no_area_has_no_solid_and_no_error(outline):
    verts, tris = draw.prism(np.asarray(outline, dtype=float), 0.0, 1.5)
    assert len(tris) == 0 or (len(verts) and tris.max() < len(verts))


@pytest.mark.parametrize("psi", [0.0, 0.7, math.pi / 2, -2.5])
def test_the_hull_bow_points_along_the_heading_in_3d(psi):
    x, y, z, w = draw.yaw_quaternion(psi)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w)], [2 * (x * y + z * w), 1 - 2 * (x * x + z * z)]])
    bow_enu = rot @ np.array([1.0, 0.0])  # local X forward
    assert np.allclose(bow_enu, [math.sin(psi), math.cos(psi)])  # (east, north) of heading psi


def test_lidar_map_cells_are_added_once():
    seen: set = set()
    first = draw.new_cells(np.array([[0.1, 0.1], [0.2, 0.15], [1.0, 1.0]]), seen, 0.25)
    again = draw.new_cells(np.array([[0.05, 0.2], [1.1, 1.1]]), seen, 0.25)
    assert len(first) == 2 and len(again) == 0 and len(seen) == 2


def test_lidar_map_cells_are_the_cells_of_the_points_anywhere_in_the_world():
    rng = np.random.default_rng(np.random.SeedSequence(7))
    pts = rng.uniform(-500.0, 500.0, (4000, 2))  # every sign of north and east
    seen: set = set()
    got = np.vstack([draw.new_cells(pts[:1500], seen, 0.25), draw.new_cells(pts, seen, 0.25)])
    want = {tuple(c) for c in np.floor(pts / 0.25).astype(int)}
    assert {tuple(c) for c in np.floor(got / 0.25).astype(int)} == want and len(got) == len(want) == len(seen)


# --------------------------------------------------------------------------- the scene, read back


def _messages(n: int = 30):
    wall = PolygonObstacle(id="wall", vertices=np.array([[20.0, -5.0], [21.0, -5.0], [21.0, 5.0], [20.0, 5.0]]))
    yield WorldGeometry(stamp=0.0, obstacles=[wall], x_min=-10, x_max=40, y_min=-20, y_max=20)
    yield Fleet(
        stamp=0.0,
        scenario="t",
        seed=0,
        vessels=[
            VesselInfo(vessel_id=vid, kind="otter", length=2.0, beam=1.08, x=0.0, y=dy, psi=0.0, lidar=LidarConfig())
            for vid, dy in (("a", 0.0), ("b", 5.0))
        ],
    )
    for vid in ("a", "b"):
        yield Mission(
            stamp=0.0,
            vessel_id=vid,
            waypoints=np.array([[10.0, 0.0]]),
            goal=Point2(x=30.0, y=0.0),
            acceptance_radius=2.0,
        )
    bearings = np.pi - np.arange(360) * (np.pi / 180)
    for k in range(n):
        t = k * 0.1
        for vid, dy in (("a", 0.0), ("b", 5.0)):
            yield VesselState(
                stamp=t,
                seq=k,
                vessel_id=vid,
                kind="otter",
                x=t,
                y=dy,
                psi=0.0,
                u=1.0,
                actuators=TwinShaft(shaft_speed_port=50.0, shaft_speed_starboard=50.0),
            )
            ranges = np.full(360, np.inf)
            ranges[170:190] = 20.0 - t
            yield LidarScan(
                stamp=t,
                seq=k,
                vessel_id=vid,
                angle_first=np.pi,
                angle_increment=-np.pi / 180,
                range_min=0.2,
                range_max=40.0,
                ranges=ranges,
            )
            yield Guidance(
                stamp=t,
                seq=k,
                vessel_id=vid,
                planner="paper",
                mode="goal" if k < n // 2 else "avoid",
                psi=0.0,
                psi_goal=0.0,
                psi_d=0.1,
                active_waypoint=0,
                distance_to_waypoint=10.0 - t,
                r_avoid=11.0,
                bearings=bearings,
                zones=np.zeros(360, np.uint8),
                costs=np.zeros(360),
            )
            yield Clearance(stamp=t, seq=k, vessel_id=vid, min_clearance=19.0 - t)


def _entities(path) -> Counter:
    rows: Counter = Counter()
    for chunk in RrdReader(path).stream():
        if not chunk.is_static:
            rows[str(chunk.entity_path)] += chunk.num_rows
        else:
            rows.setdefault(str(chunk.entity_path), 0)
    return rows


def test_scene_draws_every_view_for_every_vessel(tmp_path):
    rrd = tmp_path / "s.rrd"
    stream = rr.RecordingStream("shipsim", recording_id="scene-test")
    stream.save(str(rrd))
    scene = Scene(stream)
    for msg in _messages(30):
        scene.handle(msg)
    scene.finish()
    stream.flush()
    stream.disconnect()
    rows = _entities(rrd)
    for vid in ("a", "b"):
        for path in (
            "map/{v}/hull",
            "map/{v}/heading",
            "map/{v}/scan",
            "polar/{v}/rays",
            "polar/{v}/arrows",
            "world3d/{v}",
            "ts/speed/{v}",
            "ts/heading/{v}/psi_d",
            "ts/min_distance/{v}/ground_truth",
            "ts/min_distance/{v}/lidar",
        ):
            assert rows[f"/{path.format(v=vid)}"] == 30, path.format(v=vid)  # one row per step
        for path in ("map/{v}/route", "map/{v}/goal", "world3d/{v}/hull", "polar/{v}/circles"):
            assert f"/{path.format(v=vid)}" in rows, path
        assert any(p.startswith(f"/map/{vid}/track/") for p in rows)
        assert any(p.startswith(f"/map/{vid}/lidar_map/") for p in rows)
        assert rows[f"/events/{vid}"] == 2  # goal, then avoid
    assert "/map/obstacles" in rows and "/world3d/obstacles" in rows
    assert RrdReader(rrd).blueprints(), "the default layout travels with the file"


def test_a_state_sent_again_is_drawn_once(tmp_path):
    """A lockstep dynamics repeats a state whose step waited (lost before its subscribers
    matched): the view draws it once, so every step is one row however loaded the machine."""
    from shipsim.common.messages import VesselState

    rrd = tmp_path / "s.rrd"
    stream = rr.RecordingStream("shipsim", recording_id="repeat-test")
    stream.save(str(rrd))
    scene = Scene(stream)
    for msg in _messages(10):
        scene.handle(msg)
        if isinstance(msg, VesselState):
            scene.handle(msg)  # the same message again
    scene.finish()
    stream.flush()
    stream.disconnect()
    rows = _entities(rrd)
    assert rows["/map/a/hull"] == 10 and rows["/world3d/a"] == 10 and rows["/ts/speed/a"] == 10


def test_a_scan_that_arrives_before_its_state_is_drawn_at_the_pose_it_was_taken_from(monkeypatch):
    from shipsim.services.viewer import scene as scene_module

    poses = []
    real = scene_module.scan_hits_world
    monkeypatch.setattr(
        scene_module,
        "scan_hits_world",
        lambda x, y, psi, sc, mount: (poses.append((x, sc.stamp)), real(x, y, psi, sc, mount))[1],
    )
    stream = rr.RecordingStream("shipsim", recording_id="order")
    stream.memory_recording()
    scene = Scene(stream)
    msgs = list(_messages(3))
    head = [m for m in msgs if isinstance(m, (WorldGeometry, Fleet, Mission))]
    states = [m for m in msgs if isinstance(m, VesselState) and m.vessel_id == "a"]
    scans = [m for m in msgs if isinstance(m, LidarScan) and m.vessel_id == "a"]
    for m in head + [states[0], scans[0], scans[1], states[1], states[2], scans[2]]:  # scan 1 before state 1
        scene.handle(m)
    assert poses == [(states[k].x, scans[k].stamp) for k in range(3)]


def test_messages_that_come_before_the_fleet_are_drawn_once_it_comes():
    stream = rr.RecordingStream("shipsim", recording_id="early")
    stream.memory_recording()
    scene = Scene(stream)
    msgs = list(_messages(5))
    fleet = next(m for m in msgs if isinstance(m, Fleet))
    rest = [m for m in msgs if m is not fleet]
    for m in rest:
        scene.handle(m)
    assert scene.logged == 1  # only the geometry: nothing to draw vessels with yet
    scene.handle(fleet)
    assert scene.logged == len(msgs)


def test_messages_of_an_unknown_vessel_are_not_drawn():
    stream = rr.RecordingStream("shipsim", recording_id="unknown")
    stream.memory_recording()
    scene = Scene(stream)
    st = VesselState(
        stamp=0.0,
        vessel_id="ghost",
        kind="otter",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
    )
    assert not scene.handle(st) and scene.logged == 0


# --------------------------------------------------------------------------- sinks and processes


def test_viewer_without_a_sink_or_display_is_refused_at_once(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    t0 = time.monotonic()
    p = subprocess.run(
        [sys.executable, "-m", "shipsim.services.viewer", "--run", "r", "--spawn"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and "no display" in p.stderr and time.monotonic() - t0 < 20
    p = subprocess.run(
        [sys.executable, "-m", "shipsim.services.viewer", "--run", "r"], capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 2 and "--rrd" in p.stderr


def _other_address() -> str | None:
    """A non-loopback address of this machine, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.255.255.255", 1))  # no packet is sent: this only picks a route
            addr = s.getsockname()[0]
        except OSError:
            return None
    return None if addr.startswith("127.") else addr


@pytest.mark.integration
def test_run_writes_an_rrd_and_replay_redraws_and_serves_it_on_loopback_only(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--vessel",
            "otter",
            "--max-time",
            "12",
            "--out",
            str(tmp_path),
            "--run-id",
            "vw",
            "--view",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 1, p.stderr  # a timeout by --max-time
    assert "no display" in p.stderr  # --view without a display: said, and the run goes on
    rows = _entities(tmp_path / "vw" / "vw.rrd")
    steps = round(12 / 0.1) + 1
    for path in (
        "/map/own/hull",
        "/world3d/own",
        "/ts/speed/own",
        "/ts/min_distance/own/ground_truth",
        "/ts/heading/own/psi_d",
        "/polar/own/rays",
    ):
        assert steps - 3 <= rows[path] <= steps, (path, rows[path])  # one row per control step
    assert "/map/obstacles" in rows and "/map/own/route" in rows and "/world3d/own/hull" in rows

    again = tmp_path / "again.rrd"
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "replay", str(tmp_path / "vw"), "--rrd", str(again)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    replayed = _entities(again)
    fixed = lambda r: {k for k in r if not re.search(r"/(track|lidar_map)/\d+$", k)}  # noqa: E731
    # the same entities (batches may cut at another step at the end), but services' liveliness,
    # which only the live view sees (it is not in the recording)
    assert "/events/services" in rows
    assert fixed(rows) - {"/events/services"} == fixed(replayed)
    for path in ("/map/own/hull", "/map/own/scan", "/polar/own/rays"):
        assert abs(replayed[path] - rows[path]) <= 3, path

    proc = subprocess.Popen(
        [sys.executable, "-m", "shipsim", "replay", str(tmp_path / "vw"), "--serve"],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            m = re.search(r"serving at (http://127\.0\.0\.1:(\d+)/\S*)", line)
            if m:
                url, port = m.group(1), int(m.group(2))
        assert url, "no URL printed"
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
        other = _other_address()
        if other:
            with pytest.raises(OSError):
                socket.create_connection((other, port), timeout=2).close()
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)  # the web viewer stops slowly on a loaded machine
    assert proc.returncode == 0


def test_the_viewer_lowers_the_priority_of_every_thread_it_has():
    code = (
        "import os, rerun\n"
        "from shipsim.services.viewer.node import lower_priority\n"
        "base = os.getpriority(os.PRIO_PROCESS, 0)\n"
        "lower_priority(3)\n"
        "print(base, sorted({os.getpriority(os.PRIO_PROCESS, int(t)) for t in os.listdir('/proc/self/task')}))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    base, prios = p.stdout.split(" ", 1)
    assert _ints(prios) == [min(19, int(base) + 3)]  # Rerun's own threads too, not just the main one


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.strip().strip("[]").split(",")]


# --------------------------------------------------------------------------- the layout and the panels


def _walk(node):
    """Every view of a blueprint container tree."""
    if isinstance(node, rrb.Blueprint):
        yield from _walk(node.root_container)
    elif hasattr(node, "origin"):
        yield node
    else:
        for child in node.contents:
            yield from _walk(child)


def _views(bp) -> dict[str, object]:
    return {str(v.name): v for v in _walk(bp)}


def test_the_default_layout_has_every_view_with_its_contents():
    bp = scene_module.blueprint(["own", "two"], (0.0, 130.0, -30.0, 30.0), {"own": 40.0, "two": 40.0})
    views = _views(bp)
    kinds = Counter(type(v).__name__ for v in views.values())
    assert kinds == {
        "Spatial2DView": 3,
        "Spatial3DView": 2,
        "TimeSeriesView": 4,
        "TextDocumentView": 2,
        "TextLogView": 1,
    }, kinds
    origins = {str(v.origin) for v in views.values()}
    assert {
        "map",
        "world3d",
        "polar/own",
        "polar/two",
        "status/own",
        "status/two",
        "events",
        "ts/min_distance",
        "ts/heading",
        "ts/actuators",
        "ts/speed",
    } <= origins
    assert any("bow up" in name for name in views if name.startswith("Polar own"))
    assert any("north up" in name for name in views)
    for name, v in views.items():  # units in every time-series title
        if type(v).__name__ == "TimeSeriesView":
            assert re.search(r"\((m|deg|m/s|rudder deg, shafts rpm)\)$", name), name


def test_bow_and_chase_cameras_track_the_first_vessel():
    views = scene_module.views(["own", "two"], None, {"own": 40.0})
    for name, entity in (("bow", "world3d/own/bow"), ("chase", "world3d/own/chase")):
        eye = views[name].properties["EyeControls3D"]
        assert eye.tracking_entity.as_arrow_array().to_pylist() == [entity]  # a pinhole riding on the vessel
        assert eye.kind.as_arrow_array().to_pylist() == [int(rrb.Eye3DKind.FirstPerson.value)]  # its eye
        assert str(views[name].origin) == "world3d"


def test_time_series_show_the_whole_run_and_the_map_is_fitted():
    views = scene_module.views(["own"], (-10.0, 120.0, -30.0, 40.0), {})
    series = list(_walk(rrb.Blueprint(views["series"])))
    assert len(series) == 4
    for v in series:
        ranges = v.properties["VisibleTimeRanges"].ranges.as_arrow_array()
        assert ranges.to_pylist()[0]["timeline"] == "sim" and len(ranges) == 1
        for side in ("start", "end"):  # a union: its type code names the boundary's kind
            union = ranges.field("range").field(side)
            names = [union.type.field(i).name for i in range(union.type.num_fields)]
            assert names[union.type_codes[0].as_py()] == "Infinite", (v.name, side)
    (box,) = views["map"].properties["VisualBounds2D"].range.as_arrow_array().to_pylist()
    (u0, u1), (v0, v1) = box["x_range"], box["y_range"]
    assert u0 < -30.0 and u1 > 40.0 and v0 < -120.0 and v1 > 10.0  # the whole world box, east right, north up
    assert (u1 - u0) < 70.0 + 0.3 * 130.0 and (v1 - v0) < 1.3 * 130.0  # and not much more (margins: 5 % of 130 m)


def test_the_tracked_entities_are_drawn_and_the_bow_camera_looks_ahead(tmp_path):
    rrd = tmp_path / "s.rrd"
    stream = rr.RecordingStream("shipsim", recording_id="cams")
    stream.save(str(rrd))
    scene = Scene(stream)
    for msg in _messages(12):
        scene.handle(msg)
    scene.finish()
    stream.flush()
    stream.disconnect()
    found = {}
    for chunk in RrdReader(rrd).stream():
        path = str(chunk.entity_path)
        for col in chunk.to_record_batch().schema.names:
            found.setdefault(path, set()).add(col)
    for cam in ("bow", "chase"):  # what the 3-D views track: cameras riding on the vessel
        assert any("Pinhole" in c for c in found[f"/world3d/a/{cam}"]), cam
        assert any("Transform3D:translation" in c for c in found[f"/world3d/a/{cam}"]), cam
    assert any("Transform3D" in c for c in found["/world3d/a"])  # the vessel they ride on: moves each step
    for path in (
        "/world3d/water",
        "/world3d/obstacles",
        "/world3d/goals/a",
        "/world3d/lidar/a",
        "/map/grid/lines",
        "/map/a/marker",
        "/map/a/labels",
        "/polar/a/ticks",
        "/polar/a/rings",
        "/polar/a/legend",
        "/polar/a/arrow_labels",
        "/status/a",
    ):
        assert path in found, path
    assert any("vertex_normals" in c for c in found["/world3d/obstacles"])  # shaded


def _scene() -> tuple[Scene, list]:
    stream = rr.RecordingStream("shipsim", recording_id="panels")
    stream.memory_recording()
    logged = []
    scene = Scene(stream)
    real = stream.log
    stream.log = lambda path, *a, **k: (logged.append((path, a)), real(path, *a, **k))[1]
    return scene, logged


def _texts(logged, path) -> list[str]:
    return [a[0].text.as_arrow_array().to_pylist()[0] for p, a in logged if p == path and isinstance(a[0], rr.TextLog)]


def test_events_log_waypoints_governor_interventions_and_restarts():
    scene, logged = _scene()
    msgs = list(_messages(4))
    for m in msgs:
        scene.handle(m)
    last = [m for m in msgs if isinstance(m, Guidance) and m.vessel_id == "a"][-1]
    step = lambda t, seq, **kw: last.model_copy(update={"stamp": t, "seq": seq, **kw})  # noqa: E731
    scene.handle(step(0.5, 5, active_waypoint=1))
    scene.handle(
        step(0.6, 6, active_waypoint=1, governor=True, speed_limit=0.4, limit_reason="range_ahead", free_range=6.5)
    )
    scene.handle(
        step(0.7, 7, active_waypoint=1, governor=True, speed_limit=0.4, limit_reason="range_ahead", free_range=6.0)
    )
    scene.handle(step(0.8, 8, active_waypoint=1, governor=True, speed_limit=1.5, limit_reason="clear"))
    scene.handle(step(0.9, 0, active_waypoint=1))  # a new autonomy: its counter starts again
    scene.handle(step(1.0, 1, active_waypoint=2, mode="complete"))
    events = _texts(logged, "events/a")
    assert "a: waypoint 1 of 2 reached" in events and "a: goal reached" in events
    governor = [e for e in events if "governor" in e]
    assert governor == [
        "a: governor: speed limit 0.40 m/s (range ahead, free range 6.5 m)",
        "a: governor: clear (cruise speed)",
    ]  # once per intervention, not per step
    assert any("autonomy restarted" in e for e in events)
    assert events.index("a: mode avoid -> complete") > events.index("a: waypoint 1 of 2 reached")
    scene.service_liveliness("autonomy", True)
    scene.service_liveliness("autonomy", False)
    scene.service_liveliness("autonomy", True)
    assert _texts(logged, "events/services") == ["autonomy: gone", "autonomy: restarted (alive again)"]


def test_the_status_panel_says_where_the_vessel_is_in_its_mission():
    scene, _ = _scene()
    for m in _messages(10):
        scene.handle(m)
    text = scene._status_text("a", scene.vessels["a"])
    assert "| planner | paper |" in text and "| mode | **avoid** |" in text
    assert "| active waypoint | WP1 (1 of 2), 9.1 m |" in text  # 10 m - 0.9 m travelled
    assert "| speed | 1.00 m/s |" in text and "| contacts | 0 |" in text
    assert "| min clearance so far | 18.10 m |" in text  # the smallest of 19 - t so far
    assert "governor" not in text  # a Guidance/1 stream: no governor row


# --------------------------------------------------------------------------- drawing aids


def test_bearing_ticks_every_30_degrees_start_at_the_bow_and_sit_outside_the_range_circle():
    strips, anchors, texts = draw.bearing_ticks(40.0)
    assert len(strips) == 12 and texts[:4] == ["0", "+30", "+60", "+90"] and texts[6] == "180" and texts[-1] == "-30"
    assert np.allclose(anchors[0] / np.linalg.norm(anchors[0]), [0.0, -1.0])  # 0 is straight up: the bow
    assert np.allclose(anchors[3] / np.linalg.norm(anchors[3]), [1.0, 0.0])  # +90 to starboard (right)
    assert all(np.linalg.norm(s, axis=1).min() >= 40.0 - 1e-9 for s in strips)
    circles, ring_at, ring_texts = draw.range_rings(40.0)
    assert ring_texts == ["10 m", "20 m", "30 m", "40 m"]
    assert np.allclose(np.linalg.norm(ring_at, axis=1), [10, 20, 30, 40])
    assert [draw.nice_step(e) for e in (130.0, 40.0, 7.0)] == [20.0, 5.0, 1.0]


def test_labels_of_waypoints_are_beside_the_point_not_on_the_approach():
    goal, before = np.array([[100.0, 0.0]]), np.array([[50.0, 0.0]])  # reached heading north
    at = draw.label_offset(goal, before, 6.0)[0]
    assert abs(np.hypot(*(at - goal[0])) - 6.0) < 1e-9
    assert abs(at[1]) > 4.0  # beside: a vessel on the approach (east 0) is not under it


def test_flat_shading_keeps_the_solid_and_lights_walls_by_their_facing():
    verts, tris = draw.prism(np.array([[0, 0], [4, 0], [4, 2], [0, 2]], dtype=float), 0.0, 1.5)
    pos, nrm, rgb, idx = draw.flat_shaded(verts, tris, (200, 200, 200), sun=(0.0, -1.0, 1.0))
    assert abs(_volume(pos, idx) - 4 * 2 * 1.5) < 1e-9  # the same closed solid, faces outward
    centre = pos.mean(axis=0)
    faces = pos[idx].mean(axis=1)
    assert (np.einsum("ij,ij->i", nrm[idx[:, 0]], faces - centre) > 0).all()  # normals point out
    south = rgb[idx[:, 0]][np.isclose(nrm[idx[:, 0], 1], -1.0)]
    north = rgb[idx[:, 0]][np.isclose(nrm[idx[:, 0], 1], 1.0)]
    assert south.min() > north.max()  # the wall facing the sun is brighter than the one facing away


def test_grid_and_fit_cover_the_world_with_labels_outside_it():
    strips, anchors, texts = draw.grid_lines(-10.0, 120.0, -30.0, 40.0, 20.0, label_gap=4.0)
    assert "N 0 m" in texts and "N 120 m" in texts and "E -20 m" in texts and "E 40 m" in texts
    u = anchors[:, 0]
    v = anchors[:, 1]
    north_labels = np.array([t.startswith("N") for t in texts])
    assert (u[north_labels] < -30.0).all() and (v[~north_labels] > 10.0).all()  # west of and below the box
    (u0, u1), (v0, v1) = draw.map_bounds(-10.0, 120.0, -30.0, 40.0)
    assert u0 < u.min() and v1 > v.max()  # the fitted view holds the labels too


def test_one_colour_per_vessel_in_both_viewers():
    from shipsim.common import palette

    fox = pytest.importorskip("shipsim.services.foxglove.scene")
    assert [draw.color_of(i) for i in range(8)] == [palette.color_of(i) for i in range(8)]
    fs = fox.Scene()
    fleet = next(m for m in _messages(1) if isinstance(m, Fleet))
    fs.add(fleet)
    for i, info in enumerate(fleet.vessels):
        assert np.allclose(np.array(fs.color(info.vessel_id)) * 255, palette.color_of(i), atol=0.6)
    scene, _ = _scene()
    scene.handle(fleet)
    assert [scene.vessels[info.vessel_id].color for info in fleet.vessels] == [palette.color_of(0), palette.color_of(1)]
    assert len(set(palette.PALETTE)) == len(palette.PALETTE)


def _screenshot_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "scripts" / "screenshot_view.py"
    spec = importlib.util.spec_from_file_location("screenshot_view", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_each_screenshot_shows_its_view_alone_and_bad_input_is_refused(tmp_path, capsys):
    shots = _screenshot_script()
    layouts = shots.layouts()
    assert list(layouts) == list(shots.SHOTS)
    want = {"map": {"map"}, "polar": {"polar/own"}, "bow": {"world3d"}, "status": {"status/own", "events"}}
    for name, origins in want.items():
        views = list(_walk(layouts[name](["own"], (0.0, 100.0, -20.0, 20.0), {"own": 40.0})))
        assert {str(v.origin) for v in views} == origins, name
    assert len(list(_walk(layouts["layout"](["own"], None, {})))) == 10  # map, cameras, polar, 4 series, status, log
    assert shots.main([str(tmp_path / "no-run"), str(tmp_path / "out")]) == 2
    assert "not a run folder" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_the_viewer_component_draws_its_vessel_topics_only_and_closes_the_scene_and_sinks():
    """The viewer as a component on a host without a network: a state on its own vessel's
    key is drawn, one whose vessel id is not the key's is rejected, a tick is not a topic it
    takes; closing the host finishes the scene and closes the sinks."""
    from shipsim.common import keys
    from shipsim.common.component import Component
    from shipsim.common.host import Host
    from shipsim.common.messages import Tick, TwinShaft, VesselState
    from shipsim.services.viewer.component import Viewer

    class FakeScene:
        def __init__(self):
            self.handled, self.finished, self.vessels, self.logged = [], False, {}, 0

        def handle(self, msg):
            self.handled.append(msg)

        def flush(self):
            pass

        def service_liveliness(self, service, alive):
            pass

        def finish(self):
            self.finished = True

    class Sinks:
        closed = False

        def close(self):
            Sinks.closed = True

    def state(vid: str) -> VesselState:
        return VesselState(
            stamp=0.1,
            seq=0,
            vessel_id=vid,
            kind="otter",
            x=0.0,
            y=0.0,
            psi=0.0,
            actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
        )

    class Source(Component):
        name = "source"

        def start(self, io):
            self.own = io.publisher(keys.state(io.run, "own"), VesselState)
            self.tick = io.publisher(keys.tick(io.run), Tick)

    host = Host("unit")
    scene = FakeScene()
    viewer = Viewer(scene, Sinks())
    io = host.add(viewer)
    source = Source()
    host.add(source)
    source.own.put(state("own"))
    source.own.put(state("intruder"))
    source.tick.put(Tick(stamp=0.0, seq=0, step=0, t=0.0, dt=0.1))
    while host._local:
        host._call(host._local.popleft())
    assert [m.vessel_id for m in scene.handled] == ["own"]
    assert io.counters.snapshot()["rejected"] == 1
    assert "pub" not in {p.direction for p in io.ports}  # subscriptions and queries only
    host.close()
    assert scene.finished and Sinks.closed


def test_the_viewer_is_a_component_that_never_composes():
    from shipsim.deploy import registry

    assert registry.SERVICES["viewer"].load().__name__ == "Viewer"
    assert "viewer" not in registry.COMPOSABLE
    with pytest.raises(ValueError, match="viewer runs as its own process only"):
        registry.parse_groups(["world,viewer"])
