"""Shortest collision-free paths among obstacles: a reduced visibility graph on the obstacles
grown by a clearance, searched with Dijkstra.

May touch: shapely, scipy, numpy, hashlib. Pure (a bounded in-memory cache of results).

Method. Every obstacle is grown by the clearance (for a vessel: its half-beam plus a
margin) with shapely buffers of ``quad_segs`` segments per quarter circle, *circumscribed*:
the buffer distance is ``clearance / cos(pi / (4 quad_segs))`` (and 1 % more for polygons,
whose offset curves GEOS simplifies within 1 % of the distance), so every edge of a grown
round corner lies at least ``clearance`` from the obstacle and a path around the grown
polygons is truly collision-free at that clearance. Circles (scenario tuples
``("circle", x, y, r)``) are grown analytically (radius ``r + clearance``), never from a
fine polygon, so a circle has ``4 quad_segs`` vertices whatever its drawing resolution.
The grown obstacles are merged; the graph's nodes are the start, the goal and the convex
vertices of the merged polygons (a shortest path bends only there); its edges are the
pairs that are mutually tangent (both ends' neighbours on one side) and see each other
(the segment does not enter any grown obstacle); Dijkstra (scipy.sparse.csgraph) finds
the shortest route.

Accuracy. The result is never shorter than the true shortest path at the clearance, and
longer by at most the factor ``tan(a/2) / (a/2)`` (a = pi / (2 quad_segs)) on the arcs it
wraps plus ``clearance * (1.01 / cos(a/2) - 1)`` of offset on straight runs: with the
default ``quad_segs = 8``, 0.32 % on arcs (``tests/test_paths.py`` checks the tangent-arc
length round one disc analytically).
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict

import numpy as np
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely import STRtree
from shapely.geometry import Point
from shapely.geometry.polygon import orient
from shapely.ops import unary_union

#: Segments per quarter circle of the grown corners (default).
QUAD_SEGS = 8
#: Results kept in memory (by a hash of the geometry, the end points and the clearance).
CACHE_SIZE = 512
_CACHE: OrderedDict[str, tuple[float, list]] = OrderedDict()


def _key(obstacles: list, start, goal, clearance: float, quad_segs: int) -> str:
    h = hashlib.sha256()
    for ob in obstacles:
        h.update(repr(tuple(float(v) for v in ob[1:])).encode() if isinstance(ob, tuple) else shapely.to_wkb(ob))
    h.update(repr((tuple(map(float, start)), tuple(map(float, goal)), float(clearance), int(quad_segs))).encode())
    return h.hexdigest()


def world_key(obstacles: list, points: list, clearance: float, quad_segs: int = QUAD_SEGS) -> str:
    """A hash of the obstacles, the route's points (start, waypoints, goal) and the
    clearance: the key of a cached route length."""
    h = hashlib.sha256(_key(obstacles, points[0], points[-1], clearance, quad_segs).encode())
    h.update(repr([tuple(map(float, p)) for p in points]).encode())
    return h.hexdigest()


def geometries(scenario) -> list:
    """The obstacle geometries of a :class:`~shipsim.services.world.scenario.Scenario`
    (polygons and circle tuples, as :func:`shortest_path` takes them)."""
    return [g for _, g in scenario.obstacles]


def grow(obstacles: list, clearance: float, quad_segs: int = QUAD_SEGS) -> list:
    """The obstacles grown by ``clearance`` (m), circumscribed (see the module docstring):
    shapely polygons, merged where they overlap."""
    stretch = 1.0 / math.cos(math.pi / (4 * quad_segs))
    slack = 1.01  # GEOS simplifies offset curves within 1 % of the buffer distance
    grown = []
    for ob in obstacles:
        if isinstance(ob, tuple):  # ("circle", x, y, r)
            grown.append(Point(ob[1], ob[2]).buffer((ob[3] + clearance) * stretch, quad_segs=quad_segs))
        elif clearance > 0:
            grown.append(ob.buffer(clearance * stretch * slack, quad_segs=quad_segs))
        else:
            grown.append(ob)
    if not grown:
        return []
    merged = unary_union(grown)
    return [orient(p, 1.0) for p in getattr(merged, "geoms", [merged]) if p.geom_type == "Polygon"]


def _convex_nodes(polys: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convex vertices of every ring (material on the left of the oriented ring) and each
    one's two neighbours."""
    pts, prev, nxt = [], [], []
    for p in polys:
        for ring in [p.exterior, *p.interiors]:
            c = np.asarray(ring.coords)[:-1]
            if len(c) < 3:
                continue
            a, b = np.roll(c, 1, axis=0), np.roll(c, -1, axis=0)
            cross = (c[:, 0] - a[:, 0]) * (b[:, 1] - c[:, 1]) - (c[:, 1] - a[:, 1]) * (b[:, 0] - c[:, 0])
            keep = cross > 1e-12
            pts.append(c[keep])
            prev.append(a[keep])
            nxt.append(b[keep])
    if not pts:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty((0, 2))
    return np.concatenate(pts), np.concatenate(prev), np.concatenate(nxt)


def _tangent_pairs(
    pts: np.ndarray, to_prev: np.ndarray, to_next: np.ndarray, block: int = 256
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i < j) of nodes mutually tangent: at each end both ring neighbours lie on
    one side of the line (or on it). Rows in blocks, so memory stays O(block * n)."""

    def side_ok(rows: slice, cols: slice) -> np.ndarray:  # [u, v]: at u, the line u->v is tangent
        dx = pts[cols, 0][None, :] - pts[rows, 0][:, None]
        dy = pts[cols, 1][None, :] - pts[rows, 1][:, None]
        s1 = dx * to_prev[rows, 1][:, None] - dy * to_prev[rows, 0][:, None]
        s2 = dx * to_next[rows, 1][:, None] - dy * to_next[rows, 0][:, None]
        return s1 * s2 >= -1e-9

    n = len(pts)
    out_i, out_j = [], []
    for r0 in range(0, n, block):
        rows = slice(r0, min(r0 + block, n))
        ok = side_ok(rows, slice(0, n)) & side_ok(slice(0, n), rows).T
        i, j = np.nonzero(ok)
        i = i + r0
        keep = j > i
        out_i.append(i[keep])
        out_j.append(j[keep])
    return np.concatenate(out_i), np.concatenate(out_j)


def shortest_path(obstacles: list, start, goal, margin: float, quad_segs: int = QUAD_SEGS) -> tuple[float, list]:
    """Length (m) and vertices of the shortest path from ``start`` to ``goal`` that keeps
    ``margin`` (m) from every obstacle; ``(inf, [])`` if there is none.

    Parameters
    ----------
    obstacles : list
        Shapely polygons, or scenario obstacle geometries (polygons and
        ``("circle", x, y, r)`` tuples, :attr:`Scenario.obstacles`).
    start, goal : (float, float)
        End points (north, east), m.
    margin : float
        Clearance kept from every obstacle, m (for a vessel: half-beam plus a margin).
    quad_segs : int
        Segments per quarter circle of the grown corners (accuracy, see the module docstring).
    """
    key = _key(obstacles, start, goal, margin, quad_segs)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        length, path = _CACHE[key]
        return length, list(path)
    result = _solve(obstacles, start, goal, margin, quad_segs)
    _CACHE[key] = result
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return result[0], list(result[1])


def _solve(obstacles: list, start, goal, margin: float, quad_segs: int) -> tuple[float, list]:
    start, goal = (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1]))
    polys = grow(obstacles, margin, quad_segs)
    if any(p.intersects(Point(start)) or p.intersects(Point(goal)) for p in polys):
        return math.inf, []
    shrunk = [p.buffer(-1e-6, join_style="mitre") for p in polys]
    shrunk = [s for s in shrunk if not s.is_empty]
    tree = STRtree(shrunk) if shrunk else None
    direct = shapely.linestrings([start, goal])
    if tree is None or not len(tree.query(direct, predicate="intersects")):
        return math.dist(start, goal), [start, goal]
    c, a, b = _convex_nodes(polys)
    ends = np.array([start, goal])
    pts = np.concatenate([ends, c])
    prev = np.concatenate([ends, a])
    nxt = np.concatenate([ends, b])
    n = len(pts)
    ii, jj = _tangent_pairs(pts, prev - pts, nxt - pts)
    segs = shapely.linestrings(np.stack([pts[ii], pts[jj]], axis=1))
    blocked = np.zeros(len(segs), dtype=bool)
    hits = tree.query(segs, predicate="intersects")
    blocked[hits[0]] = True
    ii, jj = ii[~blocked], jj[~blocked]
    d = np.hypot(*(pts[ii] - pts[jj]).T)
    graph = csr_matrix((np.concatenate([d, d]), (np.concatenate([ii, jj]), np.concatenate([jj, ii]))), shape=(n, n))
    dist, pred = dijkstra(graph, indices=0, return_predecessors=True)
    if not math.isfinite(dist[1]):
        return math.inf, []
    path, k = [], 1
    while k >= 0:
        path.append((float(pts[k, 0]), float(pts[k, 1])))
        k = pred[k]
    return float(dist[1]), path[::-1]


def route_length(obstacles: list, points: list, margin: float, quad_segs: int = QUAD_SEGS) -> float:
    """Shortest collision-free length (m) through ``points`` in order (start, waypoints,
    goal), keeping ``margin`` (m); inf if some leg has no path."""
    return float(sum(shortest_path(obstacles, a, b, margin, quad_segs)[0] for a, b in zip(points[:-1], points[1:])))


def route_ratio(obstacles: list, points: list, margin: float) -> tuple[float, float]:
    """(shortest collision-free length, straight-line length) through ``points`` in order."""
    straight = sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))
    return route_length(obstacles, points, margin), straight


#: Margin of the benchmark's shortest paths beyond the hull's half-beam, m.
BENCHMARK_MARGIN = 2.0


def mission_length(
    obstacles: list, points: list, acceptance_radius: float, clearance: float, quad_segs: int = QUAD_SEGS
) -> float:
    """Shortest collision-free length (m) of a mission: from the start through the waypoints
    (``points``: start, waypoints, goal) to the goal's acceptance circle, keeping
    ``clearance`` (m). The last leg ends ``acceptance_radius`` (m) short of the goal (exact
    where the circle is open water, as the shortest distance to a point is 1-Lipschitz);
    waypoints count as points (an upper bound of the route through their circles). Inf
    where there is no path."""
    length = route_length(obstacles, points, clearance, quad_segs)
    return max(length - acceptance_radius, 0.0) if math.isfinite(length) else math.inf
