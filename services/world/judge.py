"""The ground-truth judge: hull footprints against obstacles and each other.

May touch: shapely, numpy, the compiled distances of :mod:`.clearance`, the message
models. Pure: no Zenoh, no clock.

For each vessel state the judge builds the hull footprint (a polygon from L and B, see
:func:`shipsim.common.geometry.hull_footprint`) and measures the minimum clearance to every
obstacle and every other vessel's footprint: exact for polygons, and for circles the
distance to the centre minus the radius. Clearance 0 (or overlap) is contact; a contact
begins when a vessel first touches something and ends when it is clear again. This, not
the LiDAR, decides collisions in every report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from shipsim.common.geometry import hull_footprint
from shipsim.common.messages import CircleObstacle, WorldGeometry

from .clearance import clearances

#: Within this distance of an obstacle (m) the judge measures again with shapely's exact
#: predicates, which also give the contact point and depth; farther away the compiled
#: distances of :mod:`.clearance` stand.
NEAR = 1e-6


@dataclass
class Assessment:
    """Judgement of one vessel at one instant."""

    min_clearance: float
    """Distance to the nearest obstacle or vessel, m (0 in contact, inf when alone)."""
    nearest_id: str
    """Id of that obstacle or vessel."""
    in_contact: bool
    """Touching or overlapping anything."""
    touching: dict[str, tuple[str, float, float, float]] = field(default_factory=dict)
    """Everything it touches: id -> (kind "obstacle"/"vessel", x, y, depth)."""


@dataclass
class ContactEvent:
    vessel_id: str
    other_id: str
    other_kind: str
    event: str
    x: float
    y: float
    depth: float


class Judge:
    """Keeps the obstacles indexed and the contact state of every vessel.

    Parameters
    ----------
    geometry : WorldGeometry
        The static obstacles.
    dimensions : dict
        vessel id -> (length, beam), m.
    """

    def __init__(self, geometry: WorldGeometry, dimensions: dict[str, tuple[float, float]]) -> None:
        self.dimensions = dict(dimensions)
        self.poly_ids, polys, circles, rings = [], [], [], []
        for ob in geometry.obstacles:
            if isinstance(ob, CircleObstacle):
                circles.append((ob.id, ob.center.x, ob.center.y, ob.radius))
            else:
                self.poly_ids.append(ob.id)
                polys.append(Polygon(ob.vertices))
                rings.append(np.asarray(ob.vertices, dtype=float).reshape(-1, 2))
        self.polys = polys
        self.circle_ids = [c[0] for c in circles]
        self.circles = np.ascontiguousarray(np.array([c[1:] for c in circles], dtype=float).reshape(-1, 3))
        self._rings = np.ascontiguousarray(np.vstack(rings) if rings else np.zeros((0, 2)))
        self._starts = np.concatenate([[0], np.cumsum([len(r) for r in rings])]).astype(np.int64)
        c = self.circles
        self._boxes = np.ascontiguousarray(
            np.vstack(
                [
                    np.array([[r[:, 0].min(), r[:, 1].min(), r[:, 0].max(), r[:, 1].max()] for r in rings]).reshape(
                        -1, 4
                    ),
                    np.column_stack([c[:, 0] - c[:, 2], c[:, 1] - c[:, 2], c[:, 0] + c[:, 2], c[:, 1] + c[:, 2]]),
                ]
            )
        )
        self._out = np.empty(len(self._boxes))
        self.contacts: dict[str, set[str]] = {vid: set() for vid in self.dimensions}
        self.contact_counts: dict[str, int] = {vid: 0 for vid in self.dimensions}

    def outline(self, vid: str, x: float, y: float, psi: float) -> np.ndarray:
        """The footprint's vertices (rows x, y), m."""
        length, beam = self.dimensions[vid]
        return hull_footprint(x, y, psi, length, beam)

    def footprint(self, vid: str, x: float, y: float, psi: float) -> Polygon:
        return shapely.polygons(self.outline(vid, x, y, psi))  # (the fast constructor)

    def _one(self, vid: str, outline: np.ndarray, hulls: _Hulls) -> Assessment:
        best, best_id = np.inf, ""
        touching: dict[str, tuple[str, float, float, float]] = {}

        def consider(oid, kind, dist, contact_point, depth):
            nonlocal best, best_id
            if dist < best:
                best, best_id = dist, oid
            if dist <= 0.0:
                touching[oid] = (kind, contact_point[0], contact_point[1], depth)

        # Clear water from the compiled kernel; within NEAR of anything, shapely decides.
        dist = self._out
        clearances(outline, self._rings, self._starts, self._boxes, self.circles, NEAR, dist)
        n_poly = len(self.polys)
        for i in range(n_poly):
            d = float(dist[i])
            if d > NEAR:
                consider(self.poly_ids[i], "obstacle", d, (0.0, 0.0), 0.0)
                continue
            hull, poly = hulls[vid], self.polys[i]
            d = hull.distance(poly)
            if d <= 0.0:
                inter = hull.intersection(poly)
                c = inter.centroid if not inter.is_empty else Point(shapely.shortest_line(hull, poly).coords[0])
                consider(self.poly_ids[i], "obstacle", 0.0, (c.x, c.y), _depth(hull, poly))
            else:
                consider(self.poly_ids[i], "obstacle", d, (0.0, 0.0), 0.0)
        for k in range(len(self.circles)):
            d = float(dist[n_poly + k])
            if d > NEAR:
                consider(self.circle_ids[k], "obstacle", d, (0.0, 0.0), 0.0)
                continue
            hull = hulls[vid]
            cx, cy, r = self.circles[k]
            d = hull.distance(Point(cx, cy)) - r
            if d <= 0.0:
                p = shapely.shortest_line(hull.exterior, Point(cx, cy)).coords[0]
                inside = hull.contains(Point(cx, cy))
                depth = r + (hull.exterior.distance(Point(cx, cy)) if inside else -hull.distance(Point(cx, cy)))
                consider(self.circle_ids[k], "obstacle", 0.0, p, max(0.0, depth))
            else:
                consider(self.circle_ids[k], "obstacle", d, (0.0, 0.0), 0.0)
        for other in hulls.ids:
            if other == vid:
                continue
            hull, oh = hulls[vid], hulls[other]
            d = hull.distance(oh)
            if d <= 0.0:
                inter = hull.intersection(oh)
                c = inter.centroid if not inter.is_empty else Point(shapely.shortest_line(hull, oh).coords[0])
                consider(other, "vessel", 0.0, (c.x, c.y), _depth(hull, oh))
            else:
                consider(other, "vessel", d, (0.0, 0.0), 0.0)
        return Assessment(max(0.0, float(best)), best_id, bool(touching), touching)

    def assess(self, poses: dict[str, tuple[float, float, float]]) -> tuple[dict[str, Assessment], list[ContactEvent]]:
        """Judge every vessel at its pose (x, y, psi); returns the assessments and the
        contact events (begin/end) since the previous call."""
        outlines = {vid: self.outline(vid, *pose) for vid, pose in poses.items()}
        hulls = _Hulls(outlines)
        out, events = {}, []
        for vid, outline in outlines.items():
            a = self._one(vid, outline, hulls)
            out[vid] = a
            before = self.contacts.setdefault(vid, set())
            now = set(a.touching)
            for oid in sorted(now - before):
                kind, x, y, depth = a.touching[oid]
                events.append(ContactEvent(vid, oid, kind, "begin", x, y, depth))
                self.contact_counts[vid] = self.contact_counts.get(vid, 0) + 1
            for oid in sorted(before - now):
                c = hulls[vid].centroid
                kind = "vessel" if oid in outlines else "obstacle"
                events.append(ContactEvent(vid, oid, kind, "end", c.x, c.y, 0.0))
            self.contacts[vid] = now
        return out, events


class _Hulls:
    """The footprints of one instant as shapely polygons, built only when asked for."""

    def __init__(self, outlines: dict[str, np.ndarray]) -> None:
        self.outlines = outlines
        self.ids = list(outlines)
        self._polygons: dict[str, Polygon] = {}

    def __getitem__(self, vid: str) -> Polygon:
        p = self._polygons.get(vid)
        if p is None:
            p = self._polygons[vid] = shapely.polygons(self.outlines[vid])
        return p


def _depth(a: Polygon, b: Polygon) -> float:
    """How deep two polygons overlap, m: the thickness of their intersection (twice the
    radius of its largest inscribed circle); 0 when they merely touch."""
    inter = a.intersection(b)
    if inter.is_empty or inter.area == 0.0:
        return 0.0
    line = shapely.maximum_inscribed_circle(inter, tolerance=1e-3)
    return 2.0 * float(line.length)
