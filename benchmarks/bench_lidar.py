"""LiDAR cost: microseconds per scan, against Intel Embree and shapely.

Run: ``python -m benchmarks.bench_lidar [--quick]`` (Embree needs the ``bench`` extra:
``pip install 'shipsim[bench]'``; without it the Embree rows are skipped).

Worlds: scenario2 from positions along its route; random segment worlds of 100, 1 000 and
10 000 edges, both in a fixed 200 m x 200 m area (denser) and at a fixed density (bigger).
Baselines, measured in the same run on the same rays: Embree (``embreex``) with the world
extruded to triangles (walls 2 m high, circles as 64-gons), the scene built once and one
batched call per scan; and shapely's per-ray intersection with the union of the obstacles
(the common approach). ``ratio`` = baseline / ours (> 1: we are faster).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import shapely
from shapely.geometry import LineString

from benchmarks.common import emit, machine, per_call_us
from shipsim.common.geometry import primitives
from shipsim.common.messages import LidarConfig
from shipsim.services.lidar.raycast import Grid
from shipsim.services.lidar.sensor import Lidar
from shipsim.services.world import scenario

R_MAX = 30.0


def embree_scene(seg: np.ndarray, circ: np.ndarray):
    try:
        from embreex import rtcore_scene as rtcs
        from embreex.mesh_construction import TriangleMesh
    except ImportError:
        return None
    edges = [seg]
    for cx, cy, r in circ:
        a = np.linspace(0, 2 * np.pi, 65)
        x, y = cx + r * np.cos(a), cy + r * np.sin(a)
        edges.append(np.column_stack([x[:-1], y[:-1], x[1:], y[1:]]))
    e = np.vstack(edges)
    lo = np.column_stack([e[:, 0], e[:, 1], -np.ones(len(e))])
    hi = np.column_stack([e[:, 2], e[:, 3], -np.ones(len(e))])
    lo2, hi2 = lo.copy(), hi.copy()
    lo2[:, 2] = hi2[:, 2] = 1.0
    tris = np.concatenate([np.stack([lo, hi, hi2], 1), np.stack([lo, hi2, lo2], 1)]).astype(np.float32)
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, tris)
    return scene


def embree_scan(scene, ox, oy, angles):
    n = len(angles)
    origins = np.zeros((n, 3), np.float32)
    origins[:, 0], origins[:, 1] = ox, oy
    dirs = np.zeros((n, 3), np.float32)
    dirs[:, 0], dirs[:, 1] = np.cos(angles), np.sin(angles)
    res = scene.run(origins, dirs, output=1)
    t = res["tfar"].astype(float)
    t[(res["geomID"] < 0) | (t > R_MAX)] = np.inf
    return t


def shapely_scan(union, ox, oy, angles):
    out = np.full(len(angles), np.inf)
    origin = shapely.geometry.Point(ox, oy)
    for k, a in enumerate(angles):
        ray = LineString([(ox, oy), (ox + R_MAX * math.cos(a), oy + R_MAX * math.sin(a))])
        hit = ray.intersection(union)
        if not hit.is_empty:
            out[k] = origin.distance(hit)
    return out


def random_world(n_edges: int, size: float, rng) -> tuple[np.ndarray, np.ndarray]:
    p0 = rng.uniform(-size / 2, size / 2, (n_edges, 2))
    ang = rng.uniform(0, np.pi, n_edges)
    length = rng.uniform(1.0, 8.0, n_edges)
    p1 = p0 + np.column_stack([length * np.cos(ang), length * np.sin(ang)])
    return np.hstack([p0, p1]), np.zeros((0, 3))


def bench_world(name, seg, circ, origins, rays_list, repeat, shapely_union=None, params=None):
    grid = Grid(seg, circ)
    scene = embree_scene(seg, circ)
    for n in rays_list:
        lidar = Lidar(LidarConfig(fov=2 * np.pi, resolution=2 * np.pi / n, range_min=0.0, range_max=R_MAX))
        angles0 = lidar.bearings  # heading 0: world angle = bearing
        state = {"i": 0}

        def ours():
            ox, oy = origins[state["i"] % len(origins)]
            state["i"] += 1
            lidar.scan(grid, ox, oy, 0.0)

        us = per_call_us(ours, number=max(20, 2000 // n * 10), repeat=repeat)
        extra = {"rays": n, "edges": len(seg), "circles": len(circ), **(params or {})}
        if scene is not None:
            # same answers (Embree in float32, circles as 64-gons: within a few cm)
            ox, oy = origins[0]
            a, b = embree_scan(scene, ox, oy, angles0), lidar.scan(grid, ox, oy, 0.0)
            both = np.isfinite(a) & np.isfinite(b)
            agree = float(np.max(np.abs(a[both] - b[both]))) if both.any() else 0.0

            def emb():
                ox, oy = origins[state["i"] % len(origins)]
                state["i"] += 1
                embree_scan(scene, ox, oy, angles0)

            e_us = per_call_us(emb, number=max(20, 2000 // n * 10), repeat=repeat)
            emit(
                f"lidar.{name}",
                "us_per_scan",
                us,
                "us",
                baseline=e_us,
                params={**extra, "baseline": "embree (embreex), batched", "max_range_difference_m": agree},
            )
        else:
            emit(f"lidar.{name}", "us_per_scan", us, "us", params={**extra, "baseline": "embree not installed"})
        if shapely_union is not None and n <= 720:

            def shp():
                ox, oy = origins[state["i"] % len(origins)]
                state["i"] += 1
                shapely_scan(shapely_union, ox, oy, angles0)

            s_us = per_call_us(shp, number=2, repeat=max(3, repeat // 2))
            emit(
                f"lidar.{name}",
                "us_per_scan",
                us,
                "us",
                baseline=s_us,
                params={**extra, "baseline": "shapely per-ray intersection"},
            )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 7
    print(json.dumps({"machine": machine()}), flush=True)
    sc = scenario.load("scenario2")
    seg, circ = primitives(sc.geometry())
    v = sc.spec.vessels[0]
    pts = np.array([v.start, *v.mission.waypoints, v.mission.goal], dtype=float)
    route = np.vstack([np.linspace(a, b, 8, endpoint=False) for a, b in zip(pts[:-1], pts[1:])])
    union = shapely.union_all(sc.shapes()).boundary
    bench_world("scenario2", seg, circ, route, (360, 720, 3600), repeat, union)
    rng = np.random.default_rng(np.random.SeedSequence(2026))
    for n in (100, 1000, 10_000):
        s, c = random_world(n, 200.0, rng)
        origins = rng.uniform(-90, 90, (32, 2))
        u = shapely.union_all([LineString(x.reshape(2, 2)) for x in s]) if n <= 1000 else None
        bench_world(f"random_fixed_area_{n}", s, c, origins, (720,), repeat, u, {"area_m": 200})
        size = 200.0 * math.sqrt(n / 100)
        s, c = random_world(n, size, rng)
        origins = rng.uniform(-size / 2 + 10, size / 2 - 10, (32, 2))
        bench_world(f"random_fixed_density_{n}", s, c, origins, (720,), repeat, None, {"area_m": round(size)})


if __name__ == "__main__":
    main()
