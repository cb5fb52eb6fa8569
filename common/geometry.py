"""Geometry shared by the world and the LiDAR: hull footprints and obstacle primitives.

May touch: numpy, shapely, the message models. No Zenoh, no files.

Coordinates are the world frame NED in the horizontal plane: x north, y east (m); a body
point (bx forward, by starboard) of a vessel at (x, y, psi) is at
(x + bx cos psi - by sin psi, y + bx sin psi + by cos psi).
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from .messages import CircleObstacle, LidarScan, PolygonObstacle, WorldGeometry

#: Fraction of the length over which the bow tapers to a point in a hull footprint.
BOW_FRACTION = 0.2


def wrap_angle(a: float) -> float:
    """An angle wrapped to (-pi, pi], rad."""
    w = math.remainder(a, 2 * math.pi)
    return math.pi if w == -math.pi else w


def body_to_world(x: float, y: float, psi: float, points: np.ndarray) -> np.ndarray:
    """Body-frame points (rows bx, by) to world points (rows x, y), m."""
    c, s = math.cos(psi), math.sin(psi)
    bx, by = points[:, 0], points[:, 1]
    return np.column_stack([x + bx * c - by * s, y + bx * s + by * c])


def scan_hits_world(
    x: float, y: float, psi: float, scan: LidarScan, mount: tuple[float, float] = (0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """The sensor origin (x, y) and the world points (rows x, y) of the returns of a scan
    taken at pose (x, y, psi), m (paper eqs. (10)-(11): ray k at bearing
    ``angle_first + k * angle_increment`` from the bow; rays with no return are left out).

    ``mount`` is the sensor's body-frame position (forward, starboard), m."""
    origin = body_to_world(x, y, psi, np.array([mount], dtype=float))[0]
    r = np.asarray(scan.ranges, dtype=float)
    ok = np.isfinite(r) & (r > 0)
    a = psi + scan.angle_first + scan.angle_increment * np.flatnonzero(ok)
    return origin, np.column_stack([origin[0] + r[ok] * np.cos(a), origin[1] + r[ok] * np.sin(a)])


def hull_outline(length: float, beam: float) -> np.ndarray:
    """Body-frame hull footprint: a rectangle of L x B whose bow tapers to a point over
    the forward :data:`BOW_FRACTION` of the length (counter-clockwise seen from above in
    x-north/y-east axes, first vertex the bow)."""
    half_l, half_b = length / 2, beam / 2
    shoulder = half_l - BOW_FRACTION * length
    return np.array([[half_l, 0.0], [shoulder, -half_b], [-half_l, -half_b], [-half_l, half_b], [shoulder, half_b]])


def hull_footprint(x: float, y: float, psi: float, length: float, beam: float) -> np.ndarray:
    """World-frame hull footprint polygon (rows x, y) of a vessel at pose (x, y, psi)."""
    return body_to_world(x, y, psi, hull_outline(length, beam))


def obstacle_shapes(geometry: WorldGeometry) -> list:
    """shapely geometries of every obstacle, in message order."""
    out = []
    for ob in geometry.obstacles:
        if isinstance(ob, CircleObstacle):
            out.append(Point(ob.center.x, ob.center.y).buffer(ob.radius, quad_segs=64))
        else:
            out.append(Polygon(ob.vertices))
    return out


def primitives(geometry: WorldGeometry) -> tuple[np.ndarray, np.ndarray]:
    """The exact primitives a ray can hit: segments (M, 4) ``x0, y0, x1, y1`` of every
    polygon edge and circles (K, 3) ``cx, cy, r``, float64."""
    segs = []
    circles = []
    for ob in geometry.obstacles:
        if isinstance(ob, CircleObstacle):
            circles.append((ob.center.x, ob.center.y, ob.radius))
        else:
            v = np.asarray(ob.vertices, dtype=float)
            segs.append(np.hstack([v, np.roll(v, -1, axis=0)]))
    seg = np.vstack(segs) if segs else np.zeros((0, 4))
    circ = np.array(circles, dtype=float).reshape(-1, 3)
    return np.ascontiguousarray(seg), np.ascontiguousarray(circ)


def polygon_segments(vertices: np.ndarray) -> np.ndarray:
    """Closed ring (N, 2) to its N edges as (N, 4) segments."""
    v = np.asarray(vertices, dtype=float)
    return np.hstack([v, np.roll(v, -1, axis=0)])


def world_bounds(geometry: WorldGeometry) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of the world, m."""
    return geometry.x_min, geometry.x_max, geometry.y_min, geometry.y_max


def make_polygon_obstacle(oid: str, polygon: Polygon) -> PolygonObstacle:
    """A message obstacle from a shapely polygon (exterior ring, counter-clockwise in x/y,
    closing vertex dropped)."""
    polygon = shapely.geometry.polygon.orient(polygon, sign=1.0)
    ring = np.asarray(polygon.exterior.coords)[:-1]
    return PolygonObstacle(id=oid, vertices=np.ascontiguousarray(ring, dtype="<f8"))
