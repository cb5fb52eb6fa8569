"""The raycast LiDAR: exact against analytic cases, equal to brute force, paper eq. (11) bearings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shipsim.common.messages import LidarConfig
from shipsim.services.lidar import raycast
from shipsim.services.lidar.raycast import Grid
from shipsim.services.lidar.sensor import Lidar, bearings, generator, hull_segments, ray_count

TOL = 1e-9


def square(cx, cy, h):
    v = np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])
    return np.hstack([v, np.roll(v, -1, axis=0)])


def test_distance_to_a_circle():
    g = Grid(np.zeros((0, 4)), np.array([[10.0, 3.0, 2.0]]))
    angles = np.linspace(math.atan2(3, 10) - 0.15, math.atan2(3, 10) + 0.15, 41)
    got = g.cast(0.0, 0.0, angles, 100.0)
    for a, r in zip(angles, got):
        d = np.array([math.cos(a), math.sin(a)])
        b = -np.dot(d, [10.0, 3.0])
        disc = b * b - (109.0 - 4.0)
        expect = -b - math.sqrt(disc) if disc >= 0 else math.inf
        assert (math.isinf(r) and math.isinf(expect)) or abs(r - expect) < TOL


def test_tangent_ray_grazes_the_circle():
    g = Grid(np.zeros((0, 4)), np.array([[10.0, 2.0, 2.0]]))  # the north ray from (0, 0) touches at (10, 0)
    assert abs(g.cast(0.0, 0.0, np.array([0.0]), 50.0)[0] - 10.0) < TOL


def test_wall_at_an_angle():
    wall = np.array([[5.0, -10.0, 15.0, 10.0]])  # x = 10 + y / 2
    g = Grid(wall, np.zeros((0, 3)))
    for a in np.linspace(-0.7, 0.7, 29):
        c, s = math.cos(a), math.sin(a)
        t = 10.0 / (c - s / 2)  # t c = 10 + t s / 2
        y = t * s
        expect = t if -10 <= y <= 10 else math.inf
        r = g.cast(0.0, 0.0, np.array([a]), 100.0)[0]
        assert (math.isinf(r) and math.isinf(expect)) or abs(r - expect) < TOL


def test_ray_grazing_a_corner_hits_the_corner():
    g = Grid(square(15.0, 15.0, 5.0), np.zeros((0, 3)))  # corner at (10, 10)
    r = g.cast(0.0, 0.0, np.array([math.pi / 4]), 100.0)[0]
    assert abs(r - math.hypot(10, 10)) < TOL
    g2 = Grid(square(15.0, 0.0, 5.0), np.zeros((0, 3)))  # corners at (10, -5) and (10, 5)
    a = math.atan2(5.0, 10.0)
    assert abs(g2.cast(0.0, 0.0, np.array([a]), 100.0)[0] - math.hypot(10, 5)) < TOL
    assert math.isinf(g2.cast(0.0, 0.0, np.array([a + 1e-6]), 100.0)[0])


def test_sensor_inside_an_obstacle_measures_the_boundary_from_inside():
    g = Grid(square(0.0, 0.0, 4.0), np.array([[30.0, 0.0, 5.0]]))
    angles = np.array([0.0, math.pi / 2, math.pi, 0.3])
    r = g.cast(1.0, -1.0, angles, 100.0)
    assert np.allclose(r[:3], [3.0, 5.0, 5.0], atol=TOL)
    assert abs(r[3] - 3.0 / math.cos(0.3)) < TOL
    gc = Grid(np.zeros((0, 4)), np.array([[0.0, 0.0, 5.0]]))
    assert np.allclose(gc.cast(3.0, 0.0, np.array([0.0, math.pi]), 50.0), [2.0, 8.0], atol=TOL)


def test_range_max_and_misses_are_inf():
    g = Grid(square(50.0, 0.0, 2.0), np.zeros((0, 3)))
    r = g.cast(0.0, 0.0, np.array([0.0, math.pi]), 30.0)
    assert np.isinf(r).all()
    assert abs(g.cast(0.0, 0.0, np.array([0.0]), 48.0)[0] - 48.0) < TOL
    assert math.isinf(g.cast(0.0, 0.0, np.array([0.0]), 47.999)[0])


def _brute(ox, oy, angles, r_max, seg, circ, moving=None):
    out = []
    for a in angles:
        dx, dy = math.cos(a), math.sin(a)
        best = math.inf
        for s in list(seg) + ([] if moving is None else list(moving)):
            best = min(best, raycast._hit_segment(ox, oy, dx, dy, s))
        for c in circ:
            best = min(best, raycast._hit_circle(ox, oy, dx, dy, c))
        out.append(best if best <= r_max else math.inf)
    return np.array(out)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_grid_finds_exactly_what_brute_force_finds(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    p0 = rng.uniform(-60, 60, (n, 2))
    p1 = p0 + rng.uniform(-12, 12, (n, 2))
    seg = np.hstack([p0, p1])
    circ = np.column_stack([rng.uniform(-60, 60, (8, 2)), rng.uniform(0.5, 5, 8)])
    moving = hull_segments(float(rng.uniform(-10, 10)), float(rng.uniform(-10, 10)), 0.3, 3.0, 1.0)
    g = Grid(seg, circ, cell=float(rng.uniform(1.0, 15.0)))
    ox, oy = rng.uniform(-50, 50, 2)
    angles = np.linspace(0, 2 * np.pi, 181)
    got = g.cast(ox, oy, angles, 45.0, moving)
    want = _brute(ox, oy, angles, 45.0, seg, circ, moving)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_bearings_follow_paper_eq_11():
    full = LidarConfig(fov=2 * math.pi, resolution=math.radians(1))
    assert ray_count(full) == 360
    b = bearings(full)
    assert b[0] == pytest.approx(math.pi) and b[1] - b[0] == pytest.approx(-math.radians(1))
    part = LidarConfig(fov=math.radians(90), resolution=math.radians(0.5))
    assert ray_count(part) == 181 and bearings(part)[-1] == pytest.approx(-math.radians(45))
    with pytest.raises(ValueError):
        ray_count(LidarConfig(fov=math.radians(100), resolution=math.radians(3)))


def test_bearings_are_in_the_body_frame_positive_to_starboard_with_a_mount_offset():
    cfg = LidarConfig(fov=2 * math.pi, resolution=math.pi / 2, mount_x=1.0, range_max=100)
    g = Grid(square(20.0, 30.0, 1.0), np.zeros((0, 3)))  # a box east-north-east
    lidar = Lidar(cfg)
    r = lidar.scan(g, 20.0, 10.0, 0.0)  # hull heading north at (20, 10): sensor at (21, 10)
    # bearings pi, pi/2, 0, -pi/2: the box (y from 29 to 31, x 19..21) is at +pi/2, starboard
    assert r[1] == pytest.approx(19.0, abs=TOL) and np.isinf(r[[0, 2, 3]]).all()
    r = lidar.scan(g, 20.0, 10.0, math.pi / 2)  # heading east: sensor at (20, 11), box dead ahead
    assert r[2] == pytest.approx(18.0, abs=TOL)


def test_noise_and_dropout_are_seeded_per_vessel():
    cfg = LidarConfig(noise_std=0.05, dropout=0.1, range_max=60.0)
    g = Grid(np.zeros((0, 4)), np.array([[0.0, 0.0, 50.0]]))  # inside a big circle: every ray returns
    scans = {}
    for key in [("a", 1), ("a", 1), ("b", 1), ("a", 2)]:
        scans.setdefault(key, []).append(Lidar(cfg, generator(key[1], key[0])).scan(g, 0.0, 0.0, 0.0))
    np.testing.assert_array_equal(scans[("a", 1)][0], scans[("a", 1)][1])
    assert not np.array_equal(scans[("a", 1)][0], scans[("b", 1)][0])
    assert not np.array_equal(scans[("a", 1)][0], scans[("a", 2)][0])
    r = scans[("a", 1)][0]
    finite = r[np.isfinite(r)]
    assert 0.05 < np.mean(np.isinf(r)) < 0.16 and abs(np.std(finite - 50.0) - 0.05) < 0.01
    with pytest.raises(ValueError):
        Lidar(cfg)  # noise without a generator


def test_returns_nearer_than_range_min_read_minus_inf():
    cfg = LidarConfig(resolution=math.pi / 2, range_min=1.0)
    g = Grid(square(0.0, 0.0, 0.5), np.zeros((0, 3)))
    assert np.all(Lidar(cfg).scan(g, 0.0, 0.0, 0.0) == -np.inf)
