"""A run's messages as Foxglove's well-known messages: what the export and the live server log.

May touch: numpy, shapely (triangulating obstacle tops), ``foxglove.messages``, the message
models. Pure: shipsim messages in, ``(topic, foxglove message)`` out; no file, no socket.

:class:`Scene` takes the messages of a run in order (decoded, as a subscriber gets them) and
returns what to log for each, stamped with the message's own simulation time:

============================ ============================ ==========================================
topic                        schema                       what
============================ ============================ ==========================================
``/tf``                      ``foxglove.FrameTransforms`` ``world`` -> vessel frame, every state
``/world/obstacles``         ``foxglove.SceneUpdate``     obstacles, extruded, from the geometry
``/vessel/<id>/hull``        ``foxglove.SceneUpdate``     hull footprint and bow arrow, in its frame
``/vessel/<id>/mission``     ``foxglove.SceneUpdate``     waypoints, route and goal
``/vessel/<id>/track``       ``foxglove.SceneUpdate``     the track, one entity per simulated second
``/vessel/<id>/scan``        ``foxglove.LaserScan``       every scan, in the vessel frame
============================ ============================ ==========================================

Frames are ROS's (REP 103/105, see :mod:`.frames`): ``world`` is east-north-up, a vessel's
frame (its id) forward-left-up, LaserScan angles counter-clockwise from the bow.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from foxglove import messages as fm

from shipsim.common.geometry import hull_outline
from shipsim.common.messages import (
    CircleObstacle,
    Fleet,
    LidarScan,
    Message,
    Mission,
    VesselState,
    WorldGeometry,
)
from shipsim.common.palette import PALETTE as RGB_PALETTE
from shipsim.common.palette import color01

from . import frames

WORLD = "world"
#: Height of the drawn obstacles, m (the world is 2-D).
OBSTACLE_HEIGHT = 1.5
#: Vessel colours (RGB 0..1), in fleet order: the Rerun view's (:mod:`shipsim.common.palette`).
PALETTE = tuple(color01(i) for i in range(len(RGB_PALETTE)))


def timestamp(stamp: float) -> fm.Timestamp:
    """A simulation time (s) as a Foxglove timestamp (s, ns since 0)."""
    ns = int(round(stamp * 1e9))
    return fm.Timestamp(ns // 10**9, ns % 10**9)


def _color(rgb, a: float = 1.0) -> fm.Color:
    return fm.Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def _p3(xyz) -> fm.Point3:
    return fm.Point3(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, q=(0.0, 0.0, 0.0, 1.0)) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=x, y=y, z=z), orientation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


def scan_angles(angle_first: float, angle_increment: float, n: int) -> tuple[float, float, bool]:
    """``(start_angle, end_angle, reversed)`` of a LaserScan for a shipsim scan of ``n`` rays
    whose bearing k is ``angle_first + k * angle_increment`` clockwise from the bow: Foxglove's
    angles run counter-clockwise from start to end, so the rays are reversed when the bearings
    grow (clockwise)."""
    first = frames.bearing_angle(angle_first)
    last = frames.bearing_angle(angle_first + (n - 1) * angle_increment)
    if angle_increment > 0:
        return last, first, True
    return first, last, False


def laser_scan(scan: LidarScan, mount: tuple[float, float] = (0.0, 0.0)) -> fm.LaserScan:
    """A shipsim scan as a Foxglove LaserScan in the vessel's frame (sensor at ``mount``,
    forward and starboard of the reference point, m); +inf (no return) and -inf (nearer than
    range_min) stay as they are."""
    ranges = np.asarray(scan.ranges, dtype=float)
    start, end, rev = scan_angles(scan.angle_first, scan.angle_increment, len(ranges))
    if rev:
        ranges = ranges[::-1]
    mx, my, mz = frames.body_point(mount[0], mount[1])
    return fm.LaserScan(
        timestamp=timestamp(scan.stamp),
        frame_id=scan.vessel_id,
        pose=_pose(mx, my, mz),
        start_angle=start,
        end_angle=end,
        ranges=ranges.tolist(),
        intensities=[],
    )


def frame_transform(state: VesselState) -> fm.FrameTransform:
    """``world`` -> the vessel's frame at its state."""
    x, y, z = frames.world_point(state.x, state.y, state.z)
    q = frames.quaternion(state.phi, state.theta, state.psi)
    return fm.FrameTransform(
        timestamp=timestamp(state.stamp),
        parent_frame_id=WORLD,
        child_frame_id=state.vessel_id,
        translation=fm.Vector3(x=x, y=y, z=z),
        rotation=fm.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
    )


def _extruded(ring: np.ndarray, height: float, color: fm.Color) -> fm.TriangleListPrimitive:
    """Walls and top of a polygon (world ENU vertices, rows x, y) as one triangle list."""
    pts: list[fm.Point3] = []
    n = len(ring)
    for i in range(n):
        (ax, ay), (bx, by) = ring[i], ring[(i + 1) % n]
        a0, b0, a1, b1 = (ax, ay, 0.0), (bx, by, 0.0), (ax, ay, height), (bx, by, height)
        pts += [_p3(a0), _p3(b0), _p3(b1), _p3(a0), _p3(b1), _p3(a1)]
    top = shapely.constrained_delaunay_triangles(shapely.Polygon(ring))
    for tri in shapely.get_parts(top):
        for vx, vy in list(tri.exterior.coords)[:3]:
            pts.append(_p3((vx, vy, height)))
    return fm.TriangleListPrimitive(pose=_pose(), points=pts, color=color)


def obstacles(geometry: WorldGeometry) -> fm.SceneUpdate:
    """Every obstacle, extruded to :data:`OBSTACLE_HEIGHT` with its outline at the waterline."""
    grey, edge = fm.Color(r=0.55, g=0.55, b=0.58, a=1.0), fm.Color(r=0.2, g=0.2, b=0.22, a=1.0)
    entities = []
    for ob in geometry.obstacles:
        if isinstance(ob, CircleObstacle):
            cx, cy, _ = frames.world_point(ob.center.x, ob.center.y)
            d = 2 * ob.radius
            ent = fm.SceneEntity(
                frame_id=WORLD,
                id=f"obstacle/{ob.id}",
                timestamp=timestamp(geometry.stamp),
                cylinders=[
                    fm.CylinderPrimitive(
                        pose=_pose(cx, cy, OBSTACLE_HEIGHT / 2),
                        size=fm.Vector3(x=d, y=d, z=OBSTACLE_HEIGHT),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=grey,
                    )
                ],
                metadata=[fm.KeyValuePair(key="id", value=ob.id)],
            )
        else:
            ring = np.array([frames.world_point(vx, vy)[:2] for vx, vy in np.asarray(ob.vertices)])
            ring = ring[::-1]  # NED counter-clockwise is ENU clockwise: keep the outline's orientation CCW
            ent = fm.SceneEntity(
                frame_id=WORLD,
                id=f"obstacle/{ob.id}",
                timestamp=timestamp(geometry.stamp),
                triangles=[_extruded(ring, OBSTACLE_HEIGHT, grey)],
                lines=[
                    fm.LinePrimitive(
                        type=fm.LinePrimitiveLineType.LineLoop,
                        pose=_pose(),
                        thickness=2.0,
                        scale_invariant=True,
                        points=[_p3((x, y, 0.02)) for x, y in ring],
                        color=edge,
                    )
                ],
                metadata=[fm.KeyValuePair(key="id", value=ob.id)],
            )
        entities.append(ent)
    return fm.SceneUpdate(entities=entities)


def hull(vessel_id: str, length: float, beam: float, rgb, stamp: float) -> fm.SceneUpdate:
    """The hull footprint (filled, outlined) and a bow arrow, locked to the vessel's frame."""
    outline = [frames.body_point(bx, by) for bx, by in hull_outline(length, beam)]
    fill = shapely.constrained_delaunay_triangles(shapely.Polygon([p[:2] for p in outline]))
    tris = [_p3((vx, vy, 0.05)) for tri in shapely.get_parts(fill) for vx, vy in list(tri.exterior.coords)[:3]]
    arrow = fm.ArrowPrimitive(
        pose=_pose(length / 2, 0.0, 0.1),
        shaft_length=max(1.0, length / 2),
        shaft_diameter=max(0.05, beam / 8),
        head_length=max(0.3, length / 6),
        head_diameter=max(0.15, beam / 3),
        color=_color(rgb),
    )
    ent = fm.SceneEntity(
        frame_id=vessel_id,
        id=f"hull/{vessel_id}",
        timestamp=timestamp(stamp),
        frame_locked=True,
        triangles=[fm.TriangleListPrimitive(pose=_pose(), points=tris, color=_color(rgb, 0.85))],
        lines=[
            fm.LinePrimitive(
                type=fm.LinePrimitiveLineType.LineLoop,
                pose=_pose(),
                thickness=2.0,
                scale_invariant=True,
                points=[_p3((x, y, 0.06)) for x, y, _ in outline],
                color=fm.Color(r=0.1, g=0.1, b=0.1, a=1.0),
            )
        ],
        arrows=[arrow],
    )
    return fm.SceneUpdate(entities=[ent])


def mission(m: Mission, rgb) -> fm.SceneUpdate:
    """Waypoints (spheres, numbered), the route through them and the goal."""
    wps = [frames.world_point(float(x), float(y)) for x, y in np.asarray(m.waypoints)]
    goal = frames.world_point(m.goal.x, m.goal.y)
    spheres = [
        fm.SpherePrimitive(pose=_pose(*p), size=fm.Vector3(x=0.8, y=0.8, z=0.8), color=_color(rgb, 0.8)) for p in wps
    ]
    texts = [
        fm.TextPrimitive(
            pose=_pose(p[0], p[1], 1.5),
            billboard=True,
            font_size=14.0,
            scale_invariant=True,
            color=fm.Color(r=0.1, g=0.1, b=0.1, a=1.0),
            text=f"WP{i + 1}",
        )
        for i, p in enumerate(wps)
    ]
    texts.append(
        fm.TextPrimitive(
            pose=_pose(goal[0], goal[1], 2.5),
            billboard=True,
            font_size=16.0,
            scale_invariant=True,
            color=fm.Color(r=0.0, g=0.5, b=0.0, a=1.0),
            text="goal",
        )
    )
    d = 2 * m.acceptance_radius
    goal_disc = fm.CylinderPrimitive(
        pose=_pose(goal[0], goal[1], 0.02),
        size=fm.Vector3(x=d, y=d, z=0.04),
        bottom_scale=1.0,
        top_scale=1.0,
        color=fm.Color(r=0.0, g=0.7, b=0.0, a=0.35),
    )
    route = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineStrip,
        pose=_pose(),
        thickness=1.5,
        scale_invariant=True,
        points=[_p3(p) for p in wps] or [_p3(goal)],
        color=_color(rgb, 0.5),
    )
    ent = fm.SceneEntity(
        frame_id=WORLD,
        id=f"mission/{m.vessel_id}",
        timestamp=timestamp(m.stamp),
        spheres=spheres,
        texts=texts,
        cylinders=[goal_disc],
        lines=[route],
    )
    return fm.SceneUpdate(entities=[ent])


class Scene:
    """Turns a run's messages, in order, into Foxglove messages (see the module docstring).

    Parameters
    ----------
    track_period : float
        Simulated seconds per track entity (the track is drawn in pieces so that neither the
        file nor the live stream repeats it), s.
    """

    def __init__(self, track_period: float = 1.0) -> None:
        self.track_period = float(track_period)
        self.mounts: dict[str, tuple[float, float]] = {}
        self.colors: dict[str, tuple] = {}
        self._sized: set[str] = set()
        self._track: dict[str, list] = {}
        self._piece: dict[str, int] = {}
        self._last: dict[str, float] = {}

    def color(self, vid: str):
        """The vessel's colour: its place in the Fleet (as in the Rerun view), else, for a vessel
        seen before any Fleet, the next one of :data:`PALETTE`."""
        if vid not in self.colors:
            self.colors[vid] = PALETTE[len(self.colors) % len(PALETTE)]
        return self.colors[vid]

    def add(self, message: Message) -> list[tuple[str, object]]:
        """What to log for one message: ``(topic, foxglove message)`` pairs (often none)."""
        if isinstance(message, VesselState):
            return [("/tf", fm.FrameTransforms(transforms=[frame_transform(message)])), *self._track_of(message)]
        if isinstance(message, LidarScan):
            return [
                (
                    f"/vessel/{message.vessel_id}/scan",
                    laser_scan(message, self.mounts.get(message.vessel_id, (0.0, 0.0))),
                )
            ]
        if isinstance(message, WorldGeometry):
            return [("/world/obstacles", obstacles(message))]
        if isinstance(message, Fleet):
            out = []
            for i, v in enumerate(message.vessels):
                self.colors.setdefault(v.vessel_id, PALETTE[i % len(PALETTE)])
                self.mounts[v.vessel_id] = (v.lidar.mount_x, v.lidar.mount_y)
                if v.vessel_id not in self._sized:
                    self._sized.add(v.vessel_id)
                    out.append(
                        (
                            f"/vessel/{v.vessel_id}/hull",
                            hull(v.vessel_id, v.length, v.beam, self.color(v.vessel_id), message.stamp),
                        )
                    )
            return out
        if isinstance(message, Mission):
            return [(f"/vessel/{message.vessel_id}/mission", mission(message, self.color(message.vessel_id)))]
        return []

    def _track_of(self, state: VesselState) -> list[tuple[str, object]]:
        vid = state.vessel_id
        point = frames.world_point(state.x, state.y, 0.0)
        piece = int(math.floor(state.stamp / self.track_period + 1e-9))
        pts = self._track.setdefault(vid, [])
        out = []
        if vid in self._piece and piece != self._piece[vid] and pts:
            out.append(self._track_piece(vid, self._piece[vid], pts, state.stamp))
            pts[:] = pts[-1:]  # the next piece starts where this one ended
        self._piece[vid] = piece
        self._last[vid] = state.stamp
        pts.append(point)
        return out

    def _track_piece(self, vid: str, piece: int, pts: list, stamp: float) -> tuple[str, fm.SceneUpdate]:
        line = fm.LinePrimitive(
            type=fm.LinePrimitiveLineType.LineStrip,
            pose=_pose(),
            thickness=2.0,
            scale_invariant=True,
            points=[_p3(p) for p in pts],
            color=_color(self.color(vid)),
        )
        ent = fm.SceneEntity(frame_id=WORLD, id=f"track/{vid}/{piece}", timestamp=timestamp(stamp), lines=[line])
        return f"/vessel/{vid}/track", fm.SceneUpdate(entities=[ent])

    def finish(self) -> list[tuple[str, object]]:
        """The last, unfinished piece of every track."""
        return [
            self._track_piece(vid, self._piece[vid], pts, self._last[vid])
            for vid, pts in self._track.items()
            if len(pts) > 1
        ]
