"""Pure geometry for the views: world points to view axes, polar rays, extruded meshes.

May touch: numpy, shapely, :mod:`shipsim.common.geometry`. No Rerun, no Zenoh, no files.

Frames (the world is NED in the plane: x north, y east, psi clockwise from north):

- **map** (Rerun 2-D view, whose y axis points down): ``u = east, v = -north``, so north is
  up and east is right on screen;
- **polar** (2-D, one per vessel, body frame): the bow is up and starboard right,
  ``u = r sin(b), v = -r cos(b)`` for a ray at bearing b (from the bow, positive to
  starboard) and range r;
- **3-D** (right-handed, z up): ``X = east, Y = north, Z = up``. A vessel's local frame has
  X forward, Y to port, Z up, and is turned by ``pi/2 - psi`` about Z.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
import shapely.errors
import shapely.geometry.polygon
from shapely.geometry import Polygon

from shipsim.common.geometry import hull_outline
from shipsim.common.palette import PALETTE, color_of, tint

__all__ = ["PALETTE", "color_of", "tint"]  # (the vessel colours are shared with the Foxglove export)
#: Colours of the planner's zones (paper §3.1): 0 safe, 1 obstacle, 2 extra danger (ez+/ez-).
ZONE_COLORS = np.array([(70, 190, 90), (220, 50, 50), (245, 150, 30)], dtype=np.uint8)
#: Height of extruded obstacles in the 3-D view, m.
OBSTACLE_HEIGHT = 1.5
#: Freeboard of the hull body in the 3-D view, as a fraction of the beam.
FREEBOARD_FRACTION = 0.5


#: (north, east) -> (u, v) = (east, -north): the map's axes, as a column swap and a sign.
_MAP_SIGN = np.array([1.0, -1.0])


def to_map(points_ne: np.ndarray) -> np.ndarray:
    """World points (rows north, east) in map-view axes (rows u, v), m."""
    return np.asarray(points_ne, dtype=float).reshape(-1, 2)[:, ::-1] * _MAP_SIGN


def to_enu(points_ne: np.ndarray, z: float = 0.0) -> np.ndarray:
    """World points (rows north, east) as 3-D points (rows east, north, up), m."""
    p = np.asarray(points_ne, dtype=float).reshape(-1, 2)
    out = np.empty((len(p), 3))
    out[:, :2] = p[:, ::-1]
    out[:, 2] = z
    return out


def heading_vector_map(psi: float, length: float) -> np.ndarray:
    """A heading ``psi`` (rad) as a map-view vector of ``length`` m."""
    return np.array([length * math.sin(psi), -length * math.cos(psi)])


def heading_vectors_map(angles, length: float) -> np.ndarray:
    """Headings (rad) as map-view vectors of ``length`` m (rows u, v): :func:`heading_vector_map`
    of each."""
    a = np.asarray(angles, dtype=float)
    out = np.empty((a.size, 2))
    np.multiply(length, np.sin(a), out=out[:, 0])
    np.multiply(-length, np.cos(a), out=out[:, 1])
    return out


def outline_map(outline: np.ndarray, x: float, y: float, psi: float) -> np.ndarray:
    """A body-frame outline (rows forward, starboard, m) of a vessel at pose (x, y, psi) in
    map-view axes (rows u = east, v = -north): ``to_map(body_to_world(x, y, psi, outline))``."""
    c, s = math.cos(psi), math.sin(psi)
    return outline @ np.array([[s, -c], [c, s]]) + (y, -x)


def polar_points(bearings: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """Body-frame polar points (bearing rad from the bow, positive to starboard; range m)
    in polar-view axes (rows u, v)."""
    b = np.asarray(bearings, dtype=float)
    r = np.asarray(ranges, dtype=float)
    out = np.empty((max(b.size, r.size), 2))
    np.multiply(r, np.sin(b), out=out[:, 0])
    np.multiply(r, np.cos(b), out=out[:, 1])
    np.negative(out[:, 1], out=out[:, 1])
    return out


def fan(origin: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Rays from ``origin`` to each of ``ends`` as one zig-zag polyline (origin, end 1,
    origin, end 2, ...): one strip instead of one per ray, in the axes of the inputs."""
    ends = np.asarray(ends, dtype=float).reshape(-1, 2)
    out = np.empty((2 * len(ends), 2))
    out[0::2] = origin
    out[1::2] = ends
    return out


_UNIT_CIRCLES: dict[int, np.ndarray] = {}


def circle(center: np.ndarray, radius: float, n: int = 72) -> np.ndarray:
    """A closed polyline (n + 1 points) of a circle, in the axes of ``center``."""
    unit = _UNIT_CIRCLES.get(n)
    if unit is None:
        t = np.linspace(0.0, 2 * math.pi, n + 1)
        unit = _UNIT_CIRCLES[n] = np.column_stack([np.cos(t), np.sin(t)])
    return np.asarray(center, dtype=float).reshape(2) + radius * unit


def closed(points: np.ndarray) -> np.ndarray:
    """A polyline with its first point repeated at the end."""
    return np.vstack([points, points[:1]])


def prism(outline_xy: np.ndarray, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed solid from a simple polygon (rows X, Y, any orientation) extruded from
    height ``z0`` to ``z1`` (z0 < z1): vertex positions (rows X, Y, Z) and triangle
    indices, every face wound counter-clockwise seen from outside.

    The top and bottom caps come from a constrained Delaunay triangulation, so concave
    outlines (an L-shaped wall) are filled correctly. An outline that bounds no area (fewer
    than three distinct points, all in a line, crossing itself: a hostile geometry on the
    bus, which the schema fuzz sent) has no solid: empty arrays, the 2-D outline is drawn."""
    outline_xy = np.asarray(outline_xy, dtype=float).reshape(-1, 2)
    nothing = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    if len(outline_xy) < 3 or not np.isfinite(outline_xy).all():
        return nothing
    poly = Polygon(outline_xy)
    if not poly.is_valid or not poly.area > 0:
        return nothing
    try:
        return _prism(shapely.geometry.polygon.orient(poly, sign=1.0), z0, z1)  # counter-clockwise
    except shapely.errors.GEOSException:  # a triangulation GEOS cannot do (extreme coordinates)
        return nothing


def _prism(poly: Polygon, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    ring = np.asarray(poly.exterior.coords)[:-1]
    n = len(ring)
    verts = [np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)])]
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [(i, j, n + j), (i, n + j, n + i)]
    base = 2 * n
    for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
        xy = np.asarray(shapely.geometry.polygon.orient(tri, sign=1.0).exterior.coords)[:3]
        verts += [np.column_stack([xy, np.full(3, z1)]), np.column_stack([xy[::-1], np.full(3, z0)])]
        tris += [(base, base + 1, base + 2), (base + 3, base + 4, base + 5)]  # top faces up, bottom down
        base += 6
    return np.vstack(verts), np.asarray(tris, dtype=np.uint32)


def obstacle_outline_enu(vertices_ne: np.ndarray) -> np.ndarray:
    """An obstacle outline (rows north, east) in the 3-D view's plane (rows east, north)."""
    v = np.asarray(vertices_ne, dtype=float)
    return np.column_stack([v[:, 1], v[:, 0]])


def hull_body(length: float, beam: float) -> tuple[np.ndarray, np.ndarray]:
    """The hull as a 3-D body in the vessel's local frame (X forward, Y port, Z up): the
    footprint of :func:`shipsim.common.geometry.hull_outline` extruded over a freeboard
    of ``FREEBOARD_FRACTION * beam``."""
    o = hull_outline(length, beam)
    return prism(np.column_stack([o[:, 0], -o[:, 1]]), 0.0, FREEBOARD_FRACTION * beam)


def yaw_quaternion(psi: float) -> tuple[float, float, float, float]:
    """The rotation (x, y, z, w) of a vessel's local frame in the 3-D view for heading psi."""
    half = (math.pi / 2 - psi) / 2
    return 0.0, 0.0, math.sin(half), math.cos(half)


def new_cells(points_ne: np.ndarray, seen: set, cell: float) -> np.ndarray:
    """The points of ``points_ne`` that fall in grid cells (size ``cell`` m) not in ``seen``
    (one point per new cell, at the cell centre); ``seen`` is updated. This keeps an
    accumulated LiDAR map as large as the mapped area, not as the number of scans."""
    if len(points_ne) == 0:
        return np.zeros((0, 2))
    ij = np.floor(np.asarray(points_ne, dtype=float).reshape(-1, 2) / cell).astype(np.int64)
    # one integer per cell (row and column in 32 bits each: +-2^31 cells, 500 000 km at 0.25 m)
    fresh = set(((ij[:, 0] << 32) + (ij[:, 1] & 0xFFFFFFFF)).tolist())
    fresh.difference_update(seen)
    if not fresh:
        return np.zeros((0, 2))
    seen.update(fresh)
    k = np.array(sorted(fresh), dtype=np.int64)
    cells = np.column_stack([k >> 32, (k & 0xFFFFFFFF).astype(np.int32)])  # column back to signed
    return (cells.astype(float) + 0.5) * cell


def shade(color: tuple[int, int, int], amount: float) -> tuple[int, int, int]:
    """``color`` blended toward black by ``amount`` (0: unchanged, 1: black)."""
    return tuple(int(round(c * (1.0 - amount))) for c in color)


def nice_step(extent: float, lines: int = 8) -> float:
    """A round grid spacing (1, 2 or 5 times a power of ten, m) giving about ``lines``
    lines over ``extent`` m."""
    raw = max(float(extent), 1e-9) / max(lines, 1)
    power = 10.0 ** math.floor(math.log10(raw))
    return next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw)


def grid_lines(
    x_min: float, x_max: float, y_min: float, y_max: float, step: float, label_gap: float = 0.0
) -> tuple[list[np.ndarray], np.ndarray, list[str]]:
    """A metric grid over the world box (x north, y east, m) in map-view axes: the lines
    (one strip each, at every multiple of ``step``), and label anchors with their texts
    (``N <x> m`` west of the west edge, ``E <y> m`` south of the south edge, both
    ``label_gap`` m outside the box so that the two rows do not meet at the corner)."""
    strips, anchors, texts = [], [], []
    for x in np.arange(math.ceil(x_min / step) * step, x_max + 1e-9, step):
        strips.append(to_map([[x, y_min], [x, y_max]]))
        anchors.append(to_map([[x, y_min - 1.6 * label_gap]])[0])
        texts.append(f"N {x:g} m")
    for y in np.arange(math.ceil(y_min / step) * step, y_max + 1e-9, step):
        strips.append(to_map([[x_min, y], [x_max, y]]))
        anchors.append(to_map([[x_min - label_gap, y]])[0])
        texts.append(f"E {y:g} m")
    return strips, np.asarray(anchors, dtype=float).reshape(-1, 2), texts


def map_bounds(
    x_min: float, x_max: float, y_min: float, y_max: float, margin: float = 0.05
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The map-view ranges (u, v) that fit the world box with a ``margin`` (fraction of
    the larger side) around it, wider west and south where the grid labels are."""
    pad = margin * max(x_max - x_min, y_max - y_min)
    return (y_min - 2.5 * pad, y_max + pad), (-x_max - pad, -x_min + 2 * pad)  # room for the grid labels


def label_offset(anchor_ne: np.ndarray, away_from_ne: np.ndarray, distance: float) -> np.ndarray:
    """Where to put the label of a point (rows north, east): ``distance`` m from it, on the
    side away from ``away_from_ne`` (the route's previous point, so that a vessel arriving
    along the route is not covered by the label); north-east when the two coincide."""
    a = np.asarray(anchor_ne, dtype=float).reshape(-1, 2)
    d = a - np.asarray(away_from_ne, dtype=float).reshape(-1, 2)
    n = np.hypot(d[:, 0], d[:, 1])[:, None]
    unit = np.where(n > 1e-9, d / np.where(n > 1e-9, n, 1.0), np.array([[math.sqrt(0.5), math.sqrt(0.5)]]))
    # beside the approach: turned 90 deg to starboard of the arrival direction, then a little ahead
    side = np.column_stack([-unit[:, 1], unit[:, 0]])
    return a + distance * (0.8 * side + 0.6 * unit)


def bearing_ticks(
    radius: float, every_deg: float = 30.0, tick: float = 0.06
) -> tuple[list[np.ndarray], np.ndarray, list[str]]:
    """Bearing ticks round the polar view's range circle (0 = bow, positive to starboard):
    one short strip per tick outside ``radius``, label anchors beyond them and the labels
    (degrees, ``0`` at the bow, ``180`` astern, negative to port)."""
    degs = np.arange(0.0, 360.0, every_deg)
    b = np.radians(degs)
    inner = polar_points(b, np.full(len(b), radius))
    outer = polar_points(b, np.full(len(b), radius * (1 + tick)))
    anchors = polar_points(b, np.full(len(b), radius * (1 + 2.6 * tick)))
    texts = [f"{(d + 180.0) % 360.0 - 180.0:+.0f}".replace("+0", "0").replace("-180", "180") for d in degs]
    return [np.vstack([i, o]) for i, o in zip(inner, outer)], anchors, texts


def range_rings(range_max: float, rings: int = 4) -> tuple[list[np.ndarray], np.ndarray, list[str]]:
    """Range rings of the polar view at round distances up to ``range_max`` m: the circles,
    label anchors (on the ring, at bearing 15 deg: clear of the bow ray and of the ticks)
    and the labels (``10 m`` ...)."""
    step = nice_step(range_max, rings)
    radii = np.arange(step, range_max + 1e-9, step)
    circles = [circle(np.zeros(2), r) for r in radii]
    anchors = polar_points(np.full(len(radii), math.radians(15.0)), radii)
    return circles, anchors, [f"{r:g} m" for r in radii]


def flat_shaded(
    verts: np.ndarray,
    tris: np.ndarray,
    color: tuple[int, int, int],
    sun: tuple[float, float, float] = (-0.4, -0.6, 0.7),
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A mesh split into separate triangles (no shared vertices), each with its face normal
    and a colour lit by a fixed ``sun`` (direction toward it, 3-D view axes; Lambert, with
    40 % ambient): walls facing away are darker than roofs, so extruded shapes read as
    solids even where the renderer does not light them. Returns vertex positions, normals,
    colours (rows RGB) and triangle indices."""
    tris = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if len(tris) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint8), np.zeros((0, 3), np.uint32)
    p = np.asarray(verts, dtype=float)[tris]  # (n, 3 corners, xyz)
    nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    s = np.asarray(sun, dtype=float) / np.linalg.norm(sun)
    light = 0.4 + 0.6 * np.clip(nrm @ s, 0.0, 1.0)
    rgb = np.clip(np.asarray(color, dtype=float)[None, :] * light[:, None], 0, 255).astype(np.uint8)
    n = len(tris)
    return (
        p.reshape(-1, 3),
        np.repeat(nrm, 3, axis=0),
        np.repeat(rgb, 3, axis=0),
        np.arange(3 * n, dtype=np.uint32).reshape(-1, 3),
    )


def water_plane(
    x_min: float, x_max: float, y_min: float, y_max: float, margin: float = 0.25
) -> tuple[np.ndarray, np.ndarray]:
    """A rectangle at height 0 covering the world box (x north, y east) with a ``margin``
    (fraction of the larger side) beyond it, in 3-D view axes: vertices and two triangles
    facing up."""
    pad = margin * max(x_max - x_min, y_max - y_min)
    e0, e1, n0, n1 = y_min - pad, y_max + pad, x_min - pad, x_max + pad
    verts = np.array([[e0, n0, 0.0], [e1, n0, 0.0], [e1, n1, 0.0], [e0, n1, 0.0]])
    return verts, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
