"""Distances from a hull footprint to the static obstacles, compiled.

May touch: numpy, numba (through :mod:`shipsim.common.jit`). Pure: no Zenoh, no files.

The judge needs, at every step and for every vessel, the distance from its footprint (a
small polygon) to the nearest obstacle. These kernels compute it with the plain planar
definitions (the ones GEOS uses for ``distance`` as well):

- the distance between two segments is 0 if they intersect (orientation tests), else the
  smallest of the four point-to-segment distances of their end points;
- the distance between two polygons is 0 if an edge of one crosses an edge of the other or
  one holds a vertex of the other (ray-crossing test), else the smallest edge-to-edge
  distance;
- the distance between a polygon and a circle is the distance from the polygon to the
  centre (0 if the polygon holds it) minus the radius.

Obstacles whose bounding box is farther than the best distance found so far are skipped.
Where a distance comes out near 0 the judge asks shapely again (exact predicates, contact
points, depths): these kernels only make the common case, clear water, cheap.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common.jit import njit


@njit
def _point_segment(px, py, ax, ay, bx, by):
    """Distance from point p to segment ab, m.

    The projection parameter r = (ap . ab) / |ab|^2 decides the nearest point: an end for
    r outside (0, 1), else the foot of the perpendicular, whose distance is
    |ap x ab| / |ab|^2 * |ab| (comp.graphics.algorithms FAQ, 1.02). Written the way GEOS
    evaluates it, so that the distances agree with shapely's to the last bit.
    """
    dx, dy = bx - ax, by - ay
    len2 = dx * dx + dy * dy
    if len2 == 0.0:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    r = ((px - ax) * dx + (py - ay) * dy) / len2
    if r <= 0.0:
        return math.sqrt((px - ax) * (px - ax) + (py - ay) * (py - ay))
    if r >= 1.0:
        return math.sqrt((px - bx) * (px - bx) + (py - by) * (py - by))
    s = ((ay - py) * dx - (ax - px) * dy) / len2
    return abs(s) * math.sqrt(len2)


@njit
def _orient(ax, ay, bx, by, cx, cy):
    """Sign of the turn a -> b -> c: 1 left, -1 right, 0 collinear."""
    v = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return 1 if v > 0.0 else (-1 if v < 0.0 else 0)


@njit
def _on_segment(ax, ay, bx, by, px, py):
    """Whether p, collinear with ab, lies within its bounding box."""
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@njit
def segment_distance(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments ab and cd, m (0 where they meet)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if o1 != o2 and o3 != o4:
        return 0.0
    if (
        (o1 == 0 and _on_segment(ax, ay, bx, by, cx, cy))
        or (o2 == 0 and _on_segment(ax, ay, bx, by, dx, dy))
        or (o3 == 0 and _on_segment(cx, cy, dx, dy, ax, ay))
        or (o4 == 0 and _on_segment(cx, cy, dx, dy, bx, by))
    ):
        return 0.0
    return min(
        _point_segment(ax, ay, cx, cy, dx, dy),
        _point_segment(bx, by, cx, cy, dx, dy),
        _point_segment(cx, cy, ax, ay, bx, by),
        _point_segment(dx, dy, ax, ay, bx, by),
    )


@njit
def _inside(px, py, ring, start, stop):
    """Whether point p is inside the closed ring ``ring[start:stop]`` (crossing count)."""
    inside = False
    n = stop - start
    j = stop - 1
    for i in range(start, stop):
        xi, yi = ring[i, 0], ring[i, 1]
        xj, yj = ring[j, 0], ring[j, 1]
        if (yi > py) != (yj > py) and px < (xj - xi) * (py - yi) / (yj - yi) + xi:
            inside = not inside
        j = i
    return inside and n > 2


@njit
def ring_distance(hull, ring, start, stop):
    """Distance between the polygon ``hull`` (N, 2) and the polygon ``ring[start:stop]``, m."""
    n = hull.shape[0]
    best = np.inf
    for i in range(n):
        ax, ay = hull[i, 0], hull[i, 1]
        bx, by = hull[(i + 1) % n, 0], hull[(i + 1) % n, 1]
        k = stop - 1
        for j in range(start, stop):
            d = segment_distance(ax, ay, bx, by, ring[k, 0], ring[k, 1], ring[j, 0], ring[j, 1])
            if d < best:
                best = d
                if best == 0.0:
                    return 0.0
            k = j
    if _inside(hull[0, 0], hull[0, 1], ring, start, stop) or _inside(ring[start, 0], ring[start, 1], hull, 0, n):
        return 0.0
    return best


@njit
def centre_distance(hull, cx, cy):
    """Distance from the polygon ``hull`` (N, 2) to the point (cx, cy), m (0 inside)."""
    n = hull.shape[0]
    if _inside(cx, cy, hull, 0, n):
        return 0.0
    best = np.inf
    for i in range(n):
        j = (i + 1) % n
        d = _point_segment(cx, cy, hull[i, 0], hull[i, 1], hull[j, 0], hull[j, 1])
        if d < best:
            best = d
    return best


@njit
def clearances(hull, rings, starts, boxes, circles, near, out):
    """Distances from ``hull`` to every obstacle whose box is within reach, m.

    Parameters
    ----------
    hull : ndarray, shape (N, 2)
        The footprint, m.
    rings : ndarray, shape (V, 2)
        The vertices of every polygon obstacle, one after another, m.
    starts : ndarray, shape (P + 1,)
        Polygon p is ``rings[starts[p]:starts[p + 1]]``.
    boxes : ndarray, shape (P + K, 4)
        ``x_min, y_min, x_max, y_max`` of the P polygons, then of the K circles, m.
    circles : ndarray, shape (K, 3)
        ``cx, cy, r``, m.
    near : float
        Distances up to ``near`` are always computed (the judge looks again at those), m.
    out : ndarray, shape (P + K,)
        Written: the distance to each obstacle (for circles: to the centre minus the radius,
        negative where it overlaps), or +inf where its box is farther than both ``near``
        and the nearest distance found.
    """
    hx0, hy0 = hull[:, 0].min(), hull[:, 1].min()
    hx1, hy1 = hull[:, 0].max(), hull[:, 1].max()
    n_poly = starts.shape[0] - 1
    best = np.inf
    # Boxes first: the nearest box bounds the search, most obstacles are never measured.
    gaps = np.empty(boxes.shape[0])
    for i in range(boxes.shape[0]):
        gx = max(max(boxes[i, 0] - hx1, hx0 - boxes[i, 2]), 0.0)
        gy = max(max(boxes[i, 1] - hy1, hy0 - boxes[i, 3]), 0.0)
        gaps[i] = math.hypot(gx, gy)
    for i in np.argsort(gaps):
        if gaps[i] > best and gaps[i] > near:
            out[i] = np.inf
            continue
        if i < n_poly:
            d = ring_distance(hull, rings, starts[i], starts[i + 1])
        else:
            c = i - n_poly
            d = centre_distance(hull, circles[c, 0], circles[c, 1]) - circles[c, 2]
        out[i] = d
        if d < best:
            best = d
