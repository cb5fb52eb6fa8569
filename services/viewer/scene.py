"""The paper's monitoring GUI (§4.2, Fig. 8) as Rerun entities: messages in, log calls out.

May touch: a Rerun recording stream it is given, the message models, :mod:`.draw`.
No Zenoh, no files: the live service (:mod:`.node`) and ``shipsim replay`` (:mod:`.replay`)
feed it the same messages, from the bus or from a recording.

Entity tree (``<vid>`` per vessel, one colour each), timeline ``sim`` (simulation time):

- ``map/...`` (north up, east right): ``obstacles``, ``<vid>/route`` and ``<vid>/goal``,
  ``<vid>/lidar_map/<k>`` (the LiDAR map: hits accumulated in the world frame, logged in
  batches of new grid cells), ``<vid>/scan`` (current rays and the range circle),
  ``<vid>/track/<k>`` (the past track, in batches), ``<vid>/hull``, ``<vid>/heading``,
  ``<vid>/contacts``;
- ``polar/<vid>/...`` (body frame, bow up): ``rays`` coloured by zone (safe / obstacle /
  extra danger), ``circles`` (range, r_avoid, hull), ``arrows`` (heading, goal, psi_d);
- ``world3d/...``: ``obstacles`` extruded, ``<vid>`` (transform) with ``<vid>/hull`` (3-D body);
- ``ts/min_distance/<vid>/{ground_truth,lidar}`` (m), ``ts/heading/<vid>/{psi,psi_d}`` (deg),
  ``ts/actuators/<vid>/...`` (rudder deg, shaft speeds rpm), ``ts/speed/<vid>`` (m/s);
- ``events/<vid>``: planner mode changes and contacts as text.

Cost: each log call costs ~0.1 ms of Python, so rays are drawn as one zig-zag strip per
colour, things that rarely change are logged when they change, and everything drawn per
step (poses, scans, polar rays and arrows, time series) is kept as rows and sent in columns,
one call per entity, once per :data:`BATCH_SECONDS` of simulation time or :data:`LIVE_LAG`
of wall time, whichever comes first (so a live view lags by at most that).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from shipsim.common.geometry import hull_footprint, hull_outline, scan_hits_world
from shipsim.common.messages import (CircleObstacle, Clearance, Contact, Fleet, Guidance, LidarScan, Message,
                                     Mission, RudderShaft, VesselState, WorldGeometry)

from . import draw

#: Seconds of simulation time per batch of track points, LiDAR map cells and per-step rows.
BATCH_SECONDS = 1.0
#: Longest wall time a per-step row waits before it is sent, s (the live view's lag).
LIVE_LAG = 0.1
#: Grid cell of the accumulated LiDAR map, m.
MAP_CELL = 0.25
RAD_S_TO_RPM = 60.0 / (2 * math.pi)
#: Messages kept while no Fleet has come yet (drawn once it does).
EARLY_LIMIT = 20_000


@dataclass
class _Vessel:
    index: int
    color: tuple[int, int, int]
    length: float
    beam: float
    mount: tuple[float, float]
    state: VesselState | None = None
    recent: dict = field(default_factory=dict)
    scan: LidarScan | None = None
    pending: list = field(default_factory=list)
    mode: str = ""
    track: list = field(default_factory=list)
    track_batch: int = 0
    track_t0: float = 0.0
    cells: set = field(default_factory=set)
    cells_new: list = field(default_factory=list)
    map_batch: int = 0
    map_t0: float = 0.0
    contacts: list = field(default_factory=list)
    polar_static: tuple = ()


def rgba(color: tuple[int, ...], alpha: int = 255) -> int:
    """A colour as Rerun's packed 0xRRGGBBAA (``color`` may carry its own alpha)."""
    r, g, b, *a = color
    return (int(r) << 24) | (int(g) << 16) | (int(b) << 8) | int(a[0] if a else alpha)


#: The polar view's zone colours (safe, obstacle, extra danger), packed.
ZONE_RGBA = [rgba(tuple(c)) for c in draw.ZONE_COLORS]


@dataclass
class _Rows:
    """Rows of one entity waiting to be sent as columns: a time per row and, per component,
    every instance of every row (``lengths``: instances per row)."""

    archetype: type
    times: list = field(default_factory=list)
    lengths: list = field(default_factory=list)
    fields: dict = field(default_factory=dict)


def blueprint(vessel_ids: list[str]) -> rrb.Blueprint:
    """The default layout: map and 3-D chase view on the left; polar view (a tab per
    vessel) and the time series on the right."""
    first = vessel_ids[0] if vessel_ids else ""
    chase = rrb.Spatial3DView(origin="world3d", name="Chase view",
                              eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital,
                                                             tracking_entity=f"world3d/{first}" if first else None))
    polar = [rrb.Spatial2DView(origin=f"polar/{vid}", name=f"Polar {vid}") for vid in vessel_ids]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial2DView(origin="map", name="Map (north up)"), chase, row_shares=[3, 2]),
            rrb.Vertical(rrb.Tabs(*polar) if len(polar) > 1 else (polar[0] if polar else rrb.TextLogView(
                origin="events", name="Events")),
                         rrb.TimeSeriesView(origin="ts/min_distance", name="Min distance (m)"),
                         rrb.TimeSeriesView(origin="ts/heading", name="Heading psi_d vs psi (deg)"),
                         rrb.TimeSeriesView(origin="ts/actuators", name="Actuators"),
                         rrb.TimeSeriesView(origin="ts/speed", name="Speed over ground (m/s)"),
                         row_shares=[3, 1, 1, 1, 1]),
            column_shares=[3, 2]),
        collapse_panels=True)


class Scene:
    """Turns shipsim messages into Rerun log calls on ``stream``.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log; its sinks (file, viewer, server) are the caller's business.
    """

    def __init__(self, stream: rr.RecordingStream):
        self.rec = stream
        self.vessels: dict[str, _Vessel] = {}
        self.logged = 0
        self._rows: dict[str, _Rows] = {}
        self._batch_t0: float | None = None
        self._batch_wall = time.monotonic()
        self._now = 0.0
        self._fleet_seen = False
        self._early: list[Message] = []
        self._handlers = {WorldGeometry: self._geometry, Fleet: self._fleet, Mission: self._mission,
                          VesselState: self._state, LidarScan: self._scan, Guidance: self._guidance,
                          Clearance: self._clearance, Contact: self._contact}

    # -- entry point -------------------------------------------------------------------
    def handle(self, msg: Message) -> bool:
        """Log one message; False for a message type the view does not show (ticks, health)."""
        handler = self._handlers.get(type(msg))
        if handler is None:
            return False
        vid = getattr(msg, "vessel_id", None)
        if vid is not None and vid not in self.vessels and not isinstance(msg, Fleet):
            if not self._fleet_seen and len(self._early) < EARLY_LIMIT:
                self._early.append(msg)  # before the Fleet (its one sample can come late): kept for it
            return False  # else not a vessel of the fleet: nothing to draw it with
        if not isinstance(msg, (WorldGeometry, Fleet, Mission)):
            self.rec.set_time("sim", duration=msg.stamp)
            self._now = msg.stamp
            if self._batch_t0 is None:
                self._batch_t0 = msg.stamp
            elif msg.stamp - self._batch_t0 >= BATCH_SECONDS or time.monotonic() - self._batch_wall >= LIVE_LAG:
                self.flush()
                self._batch_t0 = msg.stamp
        handler(msg)
        self.logged += 1
        if isinstance(msg, Fleet) and self._early:
            early, self._early = self._early, []
            for m in early:
                self.handle(m)
        return True

    def flush(self) -> None:
        """Send the rows batched so far, time series included (the service also calls it when
        no message has come for a while, so that a paused run is drawn up to its last step)."""
        for path, rows in self._rows.items():
            if rows.times:
                columns = rows.archetype.columns(**{k: np.asarray(v, dtype=np.uint32) if k == "colors" else v
                                                    for k, v in rows.fields.items()})
                self.rec.send_columns(path, indexes=[rr.TimeColumn("sim", duration=rows.times)],
                                      columns=columns.partition(rows.lengths))
        self._rows = {}
        self._batch_wall = time.monotonic()

    def finish(self) -> None:
        """Log what is still batched (rows, time series, the last track and LiDAR map cells)."""
        for vid, v in self.vessels.items():
            if v.state is not None:  # scans whose state never came: at the last pose known
                for sc in v.pending:
                    self._draw_scan(vid, v, sc)
                v.pending = []
            self._flush_track(vid, v)
            self._flush_map(vid, v)
        self.flush()

    # -- static ------------------------------------------------------------------------
    def _geometry(self, g: WorldGeometry) -> None:
        strips, verts, tris = [], [], []
        base = 0
        for ob in g.obstacles:
            if isinstance(ob, CircleObstacle):
                outline = draw.circle(np.array([ob.center.x, ob.center.y]), ob.radius, 48)[:-1]
            else:
                outline = np.asarray(ob.vertices, dtype=float)
            strips.append(draw.to_map(draw.closed(outline)))
            v, t = draw.prism(draw.obstacle_outline_enu(outline), 0.0, draw.OBSTACLE_HEIGHT)
            if len(v):  # (an outline that bounds no area has no solid)
                verts.append(v)
                tris.append(t + base)
                base += len(v)
        self.rec.log("map/obstacles", rr.LineStrips2D(strips, colors=(90, 90, 90), radii=0.08), static=True)
        corners = np.array([[g.x_min, g.y_min], [g.x_max, g.y_min], [g.x_max, g.y_max], [g.x_min, g.y_max]])
        self.rec.log("map/bounds", rr.LineStrips2D([draw.to_map(draw.closed(corners))], colors=(200, 200, 200),
                                                   radii=0.05), static=True)
        if verts:
            self.rec.log("world3d/obstacles", rr.Mesh3D(vertex_positions=np.vstack(verts),
                                                        triangle_indices=np.vstack(tris),
                                                        albedo_factor=(130, 130, 130, 255)), static=True)

    def _fleet(self, f: Fleet) -> None:
        self._fleet_seen = True
        known = len(self.vessels)
        for i, info in enumerate(f.vessels):
            if info.vessel_id in self.vessels:
                continue
            v = _Vessel(index=i, color=draw.color_of(i), length=info.length, beam=info.beam,
                        mount=(info.lidar.mount_x, info.lidar.mount_y))
            self.vessels[info.vessel_id] = v
            vid = info.vessel_id
            verts, tris = draw.hull_body(info.length, info.beam)
            self.rec.log(f"world3d/{vid}/hull", rr.Mesh3D(vertex_positions=verts, triangle_indices=tris,
                                                         albedo_factor=(*v.color, 255)), static=True)
            for path, name in ((f"ts/min_distance/{vid}/ground_truth", f"{vid} ground truth"),
                               (f"ts/min_distance/{vid}/lidar", f"{vid} LiDAR"),
                               (f"ts/heading/{vid}/psi", f"{vid} psi"), (f"ts/heading/{vid}/psi_d", f"{vid} psi_d"),
                               (f"ts/speed/{vid}", f"{vid} SOG")):
                dim = path.endswith(("lidar", "psi_d"))
                color = tuple(int(c * 0.6) for c in v.color) if dim else v.color
                self.rec.log(path, rr.SeriesLines(colors=color, names=name), static=True)
        if len(self.vessels) != known:  # a Fleet seen again must not reset the user's layout
            self.rec.send_blueprint(blueprint(list(self.vessels)))

    def _mission(self, m: Mission) -> None:
        v = self.vessels[m.vessel_id]
        pts = np.asarray(m.waypoints, dtype=float).reshape(-1, 2)
        route = np.vstack([pts, [[m.goal.x, m.goal.y]]])
        base = f"map/{m.vessel_id}"
        self.rec.log(f"{base}/route", rr.LineStrips2D([draw.to_map(route)], colors=(*v.color, 110), radii=0.04),
                     static=True)
        self.rec.log(f"{base}/waypoints", rr.Points2D(draw.to_map(pts), colors=v.color, radii=0.35,
                                                      labels=[f"WP{i + 1}" for i in range(len(pts))]), static=True)
        self.rec.log(f"{base}/goal", rr.Points2D(draw.to_map([[m.goal.x, m.goal.y]]), colors=v.color, radii=0.7,
                                                 labels=["goal"]), static=True)
        self.rec.log(f"{base}/acceptance", rr.LineStrips2D(
            [draw.to_map(draw.circle(p, m.acceptance_radius, 36)) for p in route], colors=(*v.color, 90),
            radii=0.02), static=True)

    # -- per step ----------------------------------------------------------------------
    def _state(self, s: VesselState) -> None:
        vid, v = s.vessel_id, self.vessels[s.vessel_id]
        v.state = s
        v.recent[s.stamp] = s
        if len(v.recent) > 64:
            del v.recent[min(v.recent)]
        base = f"map/{vid}"
        self._row(f"{base}/hull", s.stamp, rr.LineStrips2D,
                  strips=[draw.to_map(draw.closed(hull_footprint(s.x, s.y, s.psi, v.length, v.beam)))],
                  colors=[rgba(v.color)], radii=[0.05])
        self._row(f"{base}/heading", s.stamp, rr.Arrows2D, origins=draw.to_map([[s.x, s.y]]),
                  vectors=[draw.heading_vector_map(s.psi, v.length)], colors=[rgba(v.color)], radii=[0.04])
        if not v.track:
            v.track_t0 = s.stamp
        v.track.append((s.x, s.y))
        if s.stamp - v.track_t0 >= BATCH_SECONDS:
            self._flush_track(vid, v)
        self._row(f"world3d/{vid}", s.stamp, rr.Transform3D, translation=[(s.y, s.x, 0.0)],
                  quaternion=[draw.yaw_quaternion(s.psi)])
        self._scalar(f"ts/speed/{vid}", math.hypot(s.u, s.v))
        a = s.actuators
        if isinstance(a, RudderShaft):
            self._scalar(f"ts/actuators/{vid}/rudder_deg", math.degrees(a.rudder_angle))
            self._scalar(f"ts/actuators/{vid}/shaft_rpm", a.shaft_speed * RAD_S_TO_RPM)
        else:
            self._scalar(f"ts/actuators/{vid}/port_rpm", a.shaft_speed_port * RAD_S_TO_RPM)
            self._scalar(f"ts/actuators/{vid}/starboard_rpm", a.shaft_speed_starboard * RAD_S_TO_RPM)
        if v.pending and s.stamp >= v.pending[0].stamp:
            ready = [sc for sc in v.pending if sc.stamp <= s.stamp]
            v.pending = [sc for sc in v.pending if sc.stamp > s.stamp]
            for sc in ready:
                self._draw_scan(vid, v, sc)

    def _scan(self, sc: LidarScan) -> None:
        vid, v = sc.vessel_id, self.vessels[sc.vessel_id]
        v.scan = sc
        r = np.asarray(sc.ranges, dtype=float)
        finite = r[np.isfinite(r)]
        if finite.size:
            self._scalar(f"ts/min_distance/{vid}/lidar", float(finite.min()))
        if v.state is None or v.state.stamp < sc.stamp:
            v.pending = (v.pending + [sc])[-50:]  # its state is still on the way (another key, another
            return                                # thread): drawn when it comes
        self._draw_scan(vid, v, sc)

    def _draw_scan(self, vid: str, v: _Vessel, sc: LidarScan) -> None:
        """Draw a scan at the pose it was taken from: the newest state not after it."""
        before = [t for t in v.recent if t <= sc.stamp]
        s = v.recent[max(before)] if before else v.state
        origin, hits = scan_hits_world(s.x, s.y, s.psi, sc, v.mount)
        o_map = draw.to_map(origin[None, :])
        h_map = draw.to_map(hits)
        self._row(f"map/{vid}/scan", sc.stamp, rr.LineStrips2D,
                  strips=[draw.fan(o_map[0], h_map), draw.circle(o_map[0], sc.range_max)],
                  colors=[rgba(v.color, 60), rgba(v.color, 80)], radii=[0.01, 0.02])
        if not v.cells_new and not v.cells:
            v.map_t0 = sc.stamp
        fresh = draw.new_cells(hits, v.cells, MAP_CELL)
        if len(fresh):
            v.cells_new.append(fresh)
        if sc.stamp - v.map_t0 >= BATCH_SECONDS:
            self.rec.set_time("sim", duration=sc.stamp)  # the batch at the scan that closed it
            self._flush_map(vid, v)
            self.rec.set_time("sim", duration=self._now)
            v.map_t0 = sc.stamp

    def _guidance(self, g: Guidance) -> None:
        vid, v = g.vessel_id, self.vessels[g.vessel_id]
        self._scalar(f"ts/heading/{vid}/psi", math.degrees(g.psi))
        self._scalar(f"ts/heading/{vid}/psi_d", math.degrees(g.psi_d))
        if g.mode != v.mode:
            self.rec.log(f"events/{vid}", rr.TextLog(f"{vid}: mode {v.mode or '-'} -> {g.mode}", level="INFO"))
            v.mode = g.mode
        base = f"polar/{vid}"
        bearings = np.asarray(g.bearings, dtype=float)
        sc = v.scan
        if sc is not None and len(sc.ranges) == len(bearings):
            zones = np.asarray(g.zones, dtype=np.int64)
            r = np.asarray(sc.ranges, dtype=float)
            ends = draw.polar_points(bearings, np.where(np.isfinite(r), np.minimum(r, sc.range_max), sc.range_max))
            fans = [draw.fan(np.zeros(2), ends[zones == z]) for z in range(3)]  # one strip per zone
            self._row(f"{base}/rays", g.stamp, rr.LineStrips2D, strips=fans, colors=ZONE_RGBA, radii=[0.02] * 3)
            static = (sc.range_max, g.r_avoid)
            if static != v.polar_static:  # circles and hull change only with the sensor or r_avoid
                v.polar_static = static
                self.rec.log(f"{base}/circles", rr.LineStrips2D(
                    [draw.circle(np.zeros(2), sc.range_max), draw.circle(np.zeros(2), g.r_avoid),
                     draw.polar_points(*_polar_of_outline(v.length, v.beam))],
                    colors=[(160, 160, 160), (220, 50, 50), v.color], radii=[0.02, 0.04, 0.03],
                    labels=["range", "r_avoid", ""]))
        reach = g.r_avoid * 1.2
        self._row(f"{base}/arrows", g.stamp, rr.Arrows2D, origins=np.zeros((3, 2)),
                  vectors=draw.polar_points([0.0, g.psi_goal - g.psi, g.psi_d - g.psi], [reach] * 3),
                  colors=[rgba(v.color), rgba((40, 40, 40)), rgba((30, 90, 230))], radii=[0.06] * 3,
                  labels=["heading", "goal", "psi_d"])

    def _clearance(self, c: Clearance) -> None:
        if math.isfinite(c.min_clearance):
            self._scalar(f"ts/min_distance/{c.vessel_id}/ground_truth", c.min_clearance)

    def _contact(self, c: Contact) -> None:
        v = self.vessels[c.vessel_id]
        text = f"{c.vessel_id}: contact {c.event} with {c.other_kind} {c.other_id}, depth {c.depth:.2f} m"
        self.rec.log(f"events/{c.vessel_id}", rr.TextLog(text, level="WARN" if c.event == "begin" else "INFO"))
        if c.event == "begin":
            v.contacts.append((c.point.x, c.point.y))
            self.rec.log(f"map/{c.vessel_id}/contacts", rr.Points2D(draw.to_map(np.array(v.contacts)),
                                                                    colors=(255, 0, 0), radii=0.4))

    # -- batches -----------------------------------------------------------------------
    def _row(self, path: str, t: float, archetype: type, **fields) -> None:
        """One row (time ``t``) of ``path``: every field a sequence with one entry per
        instance (colours packed by :func:`rgba`), the same count in each."""
        rows = self._rows.get(path)
        if rows is None:
            rows = self._rows[path] = _Rows(archetype)
        rows.times.append(t)
        n = 0
        for name, values in fields.items():
            rows.fields.setdefault(name, []).extend(values)
            n = len(values)
        rows.lengths.append(n)

    def _scalar(self, path: str, value: float) -> None:
        """One time-series value at the current time (a log call per value would cost most
        of the view's time: it goes out with the other rows)."""
        self._row(path, self._now, rr.Scalars, scalars=[value])

    def _flush_track(self, vid: str, v: _Vessel) -> None:
        if len(v.track) < 2:
            return
        self.rec.log(f"map/{vid}/track/{v.track_batch}", rr.LineStrips2D([draw.to_map(np.array(v.track))],
                                                                         colors=v.color, radii=0.05))
        v.track_batch += 1
        v.track = v.track[-1:]  # the next batch starts where this one ended
        v.track_t0 = v.state.stamp if v.state is not None else v.track_t0

    def _flush_map(self, vid: str, v: _Vessel) -> None:
        if not v.cells_new:
            return
        self.rec.log(f"map/{vid}/lidar_map/{v.map_batch}", rr.Points2D(draw.to_map(np.vstack(v.cells_new)),
                                                                       colors=(*v.color, 200), radii=0.1))
        v.map_batch += 1
        v.cells_new = []


def _polar_of_outline(length: float, beam: float) -> tuple[np.ndarray, np.ndarray]:
    """The hull footprint as (bearings, ranges) about the hull centre, closed."""
    o = draw.closed(hull_outline(length, beam))
    return np.arctan2(o[:, 1], o[:, 0]), np.hypot(o[:, 0], o[:, 1])
