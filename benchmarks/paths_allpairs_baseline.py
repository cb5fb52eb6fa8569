"""Baseline of ``bench_planners``: shipsim's former shortest-path solver, kept unchanged for
comparison (an all-pairs visibility graph over every vertex of the obstacles grown with
inscribed buffers; every pair tested against every grown obstacle).

May touch: shapely, scipy. Not used by shipsim itself.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
import shapely
from shapely import STRtree
from shapely.geometry import Point
from shapely.ops import unary_union


def shortest_path(shapes: list, start, goal, margin: float, quad_segs: int = 4) -> tuple[float, list]:
    """Length (m) and vertices of the shortest path from ``start`` to ``goal`` that keeps
    ``margin`` from every obstacle; (inf, []) if there is none."""
    grown = unary_union([s.buffer(margin, quad_segs=quad_segs) for s in shapes]) if shapes else None
    polys = [] if grown is None else list(getattr(grown, "geoms", [grown]))
    if any(p.contains(Point(start)) or p.contains(Point(goal)) for p in polys):
        return math.inf, []
    nodes = [tuple(start), tuple(goal)]
    for p in polys:
        nodes.extend(tuple(c) for c in np.asarray(p.exterior.coords)[:-1])
    shrunk = [p.buffer(-1e-6) for p in polys]
    n = len(nodes)
    ii, jj = np.triu_indices(n, k=1)
    pts = np.asarray(nodes, dtype=float)
    segs = shapely.linestrings(np.stack([pts[ii], pts[jj]], axis=1))
    blocked = np.zeros(len(segs), dtype=bool)
    if shrunk:
        hits = STRtree(shrunk).query(segs, predicate="intersects")
        blocked[hits[0]] = True
    ok = ~blocked
    d = np.hypot(*(pts[ii[ok]] - pts[jj[ok]]).T)
    rows = np.concatenate([ii[ok], jj[ok]])
    cols = np.concatenate([jj[ok], ii[ok]])
    weights = np.concatenate([d, d])
    graph = csr_matrix((weights, (rows, cols)), shape=(n, n))
    dist, pred = dijkstra(graph, indices=0, return_predecessors=True)
    if not math.isfinite(dist[1]):
        return math.inf, []
    path, k = [], 1
    while k >= 0:
        path.append(nodes[k])
        k = pred[k]
    return float(dist[1]), path[::-1]


def route_ratio(shapes: list, points: list, margin: float) -> tuple[float, float]:
    """(shortest collision-free length, straight-line length) through ``points`` in order."""
    total = straight = 0.0
    for a, b in zip(points[:-1], points[1:]):
        length, _ = shortest_path(shapes, a, b, margin)
        total += length
        straight += math.dist(a, b)
    return total, straight
