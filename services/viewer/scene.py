"""The paper's monitoring GUI (§4.2, Fig. 8) as Rerun entities: messages in, log calls out.

May touch: a Rerun recording stream it is given, the message models, :mod:`.draw`.
No Zenoh, no files: the live service (:mod:`.node`) and ``shipsim replay`` (:mod:`.replay`)
feed it the same messages, from the bus or from a recording.

Entity tree (``<vid>`` per vessel, one colour each: :mod:`shipsim.common.palette`, the same
as the Foxglove export's), timeline ``sim`` (simulation time):

- ``map/...`` (north up, east right): ``grid/{lines,labels}`` (metres), ``obstacles``,
  ``bounds``, ``<vid>/route``, ``<vid>/waypoints`` and ``<vid>/goal`` (labels beside the
  points, not on them: ``<vid>/labels``), ``<vid>/lidar_map/<k>`` (the LiDAR map: hits
  accumulated in the world frame, logged in batches of new grid cells, a darker shade of the
  vessel's colour), ``<vid>/scan`` (current rays, a light tint, and the range circle),
  ``<vid>/track/<k>`` (the past track, the vessel's colour, in batches), ``<vid>/hull`` (to
  scale), ``<vid>/marker`` (a dot of constant screen size), ``<vid>/heading`` (the heading
  and the desired heading psi_d in force: arrows of constant line width), ``<vid>/contacts``;
- ``polar/<vid>/...`` (body frame, bow up): ``rays`` coloured by zone (safe / obstacle /
  extra danger), ``circles`` (range, r_avoid, hull), ``rings`` and ``ring_labels`` (numbered
  range rings), ``ticks`` and ``tick_labels`` (bearings every 30 deg, 0 = bow), ``legend``
  (the zone colours and arrows, once), ``arrows`` (heading, goal, psi_d) and
  ``arrow_labels`` (at the tips, at three different lengths so that they stay apart);
- ``world3d/...`` (east, north, up): ``water``, ``obstacles`` extruded and shaded,
  ``goals/<vid>`` (a post), ``lidar/<vid>`` (the current hits), ``<vid>`` (transform) with
  ``<vid>/hull`` (3-D body) and ``<vid>/bow`` (a pinhole camera at the bow, looking ahead:
  the bow view tracks it);
- ``ts/min_distance/<vid>/{ground_truth,lidar}`` (m), ``ts/heading/<vid>/{psi,psi_d}`` (deg),
  ``ts/actuators/<vid>/...`` (rudder deg, shaft speeds rpm), ``ts/speed/<vid>`` (m/s);
- ``status/<vid>``: a Markdown panel (planner, mode, waypoint of total and distance, speed,
  minimum clearance so far, contacts, the governor's limit when there is one), every
  :data:`STATUS_SECONDS` of simulation time;
- ``events/<vid>``, ``events/services``: mode changes, waypoints reached, contacts, the
  governor's interventions (Guidance/2; a Guidance/1 stream has none), restarts (a
  publisher's ``seq`` starting again; a service's liveliness coming back).

Cost: each log call costs ~0.1 ms of Python, so rays are drawn as one zig-zag strip per
colour, things that rarely change are logged when they change (styles once, static), and
everything drawn per step (poses, scans, polar rays and arrows, time series) is kept as
rows (:class:`~.columns.Rows`: flat numbers, turned into Arrow arrays at once, not value by
value by the SDK) and sent in columns, one ``send_columns`` call per entity, once per
:data:`BATCH_SECONDS` of simulation time or :data:`LIVE_LAG` of wall time
(:data:`LOCKSTEP_LAG` in a lockstep run), whichever comes first (so a live view lags by at
most that); the track and LiDAR map batches (an entity
each, at least :data:`TRACK_SECONDS` long) close with them. The stream's clock is set only
for what is logged at once (events, contacts, batches): rows carry their own times.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from shipsim.common.geometry import hull_outline, scan_hits_world
from shipsim.common.messages import (
    CircleObstacle,
    Clearance,
    Contact,
    Fleet,
    Guidance,
    LidarScan,
    Message,
    Mission,
    RudderShaft,
    VesselInfo,
    VesselState,
    WorldGeometry,
)

from . import draw
from .columns import Rows

#: Seconds of simulation time per batch of per-step rows (one ``send_columns`` call per entity
#: and batch: each costs ~0.15 ms however many rows it carries).
BATCH_SECONDS = 10.0
#: Longest wall time a per-step row waits before it is sent, s (the live view's lag): in a
#: realtime run, and in a lockstep one (which goes as fast as it can: 0.5 s of wall time is
#: several simulated seconds there, and each batch costs the same however long).
LIVE_LAG = 0.2
LOCKSTEP_LAG = 0.5
#: Least simulation time a batch of track points or of LiDAR map cells spans, s: each batch is
#: an entity of its own, logged with the rows that close it.
TRACK_SECONDS = 1.0
#: Grid cell of the accumulated LiDAR map, m.
MAP_CELL = 0.25
RAD_S_TO_RPM = 60.0 / (2 * math.pi)
#: Messages kept while no Fleet has come yet (drawn once it does).
EARLY_LIMIT = 20_000
#: Seconds of simulation time between two rows of a vessel's status panel.
STATUS_SECONDS = 0.5
#: Screen size of the vessel marker (radius) and width of the map's arrows, UI points
#: (Rerun: a negative radius is in UI points, so it keeps its size at any zoom).
MARKER_UI = 5.0
ARROW_UI = 1.5
#: Length of the map's heading arrows: this fraction of the world's larger side, and at
#: least three hull lengths, m.
ARROW_FRACTION = 0.06
#: Distance of a waypoint's label from it: this fraction of the world's larger side (at least
#: 1.5 acceptance radii), m.
LABEL_FRACTION = 0.07
#: Height of the bow camera above the deck, m, and its vertical field of view, deg.
BOW_EYE_HEIGHT = 0.6
BOW_FOV_DEG = 60.0
#: Height of the drawn LiDAR hits above the water in the 3-D view, m.
HITS_HEIGHT = 0.3
#: Colours of the map grid, water, obstacles and the polar view's fixed lines (RGB).
GRID_RGB = (215, 215, 215)
WATER_RGB = (70, 120, 160)
OBSTACLE_RGB = (150, 140, 125)
R_AVOID_RGB = (190, 60, 190)
GOAL_RGB = (110, 110, 110)
PSI_D_RGB = (20, 20, 20)
#: The whole run, whatever the cursor: the time series' data and their x axis.
WHOLE_RANGE = rrb.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
WHOLE_RUN = rrb.VisibleTimeRange("sim", range=WHOLE_RANGE)
#: The chase camera: this many hull lengths behind the vessel, at this height (hull
#: lengths), looking down by this angle, deg.
CHASE_BACK = 6.0
CHASE_UP = 2.5
CHASE_PITCH_DEG = 20.0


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
    hits: list = field(default_factory=list)
    """LiDAR hits (world frame) since the last LiDAR map batch: their new cells go in the next."""
    map_batch: int = 0
    map_t0: float = 0.0
    contacts: list = field(default_factory=list)
    polar_static: tuple = ()
    outline: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """The hull footprint, body frame (rows forward, starboard), closed, m."""
    kind: str = ""
    waypoints: int = 0
    guidance: Guidance | None = None
    clearance_min: float = math.inf
    contact_count: int = 0
    status_t: float = -math.inf
    limiting: str | None = None
    seq: dict = field(default_factory=dict)


def views(
    vessel_ids: list[str],
    bounds: tuple[float, float, float, float] | None = None,
    ranges: dict[str, float] | None = None,
) -> dict[str, object]:
    """The views of the default layout by name: ``map``, ``bow``, ``chase``, ``polar`` (tabs
    when several vessels), ``status`` (the status panels over the events log) and ``series``
    (the four time series in a 2 x 2 grid).

    The map is fitted to ``bounds`` = (x_min, x_max, y_min, y_max) of the world, m, when
    known. Both 3-D views follow the first vessel, each tracking a pinhole camera that rides
    on it (the eye is the camera): ``world3d/<vid>/bow`` at the bow looking ahead,
    ``world3d/<vid>/chase`` behind and above it looking ahead and down. Each polar view is
    fitted to its LiDAR's range (``ranges``: vid -> range_max, m) with room for the legend.
    The time series show the whole run, whatever the time cursor."""
    first = vessel_ids[0] if vessel_ids else ""
    sky = (190, 215, 235)
    out: dict[str, object] = {}
    if first:
        out["bow"] = rrb.Spatial3DView(
            origin="world3d",
            name=f"Bow camera {first}",
            line_grid=rrb.LineGrid3D(visible=False),
            background=sky,
            eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.FirstPerson, tracking_entity=f"world3d/{first}/bow"),
        )
    track = f"world3d/{first}/chase" if first else None
    out["chase"] = rrb.Spatial3DView(
        origin="world3d",
        name=f"Chase camera {first}".strip(),
        line_grid=rrb.LineGrid3D(visible=False),
        background=sky,
        eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.FirstPerson, tracking_entity=track),
    )
    fit = {}
    if bounds is not None:
        u, v = draw.map_bounds(*bounds)
        fit = {"visual_bounds": rrb.VisualBounds2D(x_range=u, y_range=v)}
    out["map"] = rrb.Spatial2DView(origin="map", name="Map (north up, east right; grid in m)", **fit)

    def tabs(items: list):
        return items[0] if len(items) == 1 else rrb.Tabs(*items)

    if vessel_ids:
        out["polar"] = tabs(
            [
                rrb.Spatial2DView(
                    origin=f"polar/{vid}",
                    name=f"Polar {vid} (bow up, body frame)",
                    **_polar_fit((ranges or {}).get(vid)),
                )
                for vid in vessel_ids
            ]
        )
    events = rrb.TextLogView(origin="events", name="Events")
    out["status"] = (
        rrb.Vertical(
            tabs([rrb.TextDocumentView(origin=f"status/{vid}", name=f"Status {vid}") for vid in vessel_ids]),
            events,
            row_shares=[2, 1],
        )
        if vessel_ids
        else events
    )
    out["series"] = rrb.Grid(
        *[
            rrb.TimeSeriesView(
                origin=f"ts/{topic}",
                name=name,
                time_ranges=[WHOLE_RUN],
                axis_x=rrb.TimeAxis(view_range=WHOLE_RANGE),
                plot_legend=rrb.PlotLegend(corner=corner, visible=True),
            )
            for topic, name, corner in (
                ("min_distance", "Minimum distance (m)", rrb.Corner2D.RightTop),
                ("heading", "Heading psi and desired psi_d (deg)", rrb.Corner2D.RightBottom),
                ("actuators", "Actuators (rudder deg, shafts rpm)", rrb.Corner2D.RightBottom),
                ("speed", "Speed over ground (m/s)", rrb.Corner2D.RightBottom),
            )
        ],
        grid_columns=2,
    )
    return out


def _polar_fit(range_max: float | None) -> dict:
    """The polar view's bounds for a LiDAR range (m): the circle, its bearing labels and, to
    the left, the legend of :meth:`Scene._polar_static`."""
    if not range_max:
        return {}
    r = range_max
    return {"visual_bounds": rrb.VisualBounds2D(x_range=(-2.15 * r, 1.3 * r), y_range=(-1.3 * r, 1.3 * r))}


def time_panel() -> rrb.TimePanel:
    """The time panel: timeline ``sim``, following the newest data (a live run as it goes, a
    finished one at its end)."""
    return rrb.TimePanel(timeline="sim", play_state="following", state="collapsed")


def blueprint(
    vessel_ids: list[str],
    bounds: tuple[float, float, float, float] | None = None,
    ranges: dict[str, float] | None = None,
) -> rrb.Blueprint:
    """The default layout of :func:`views`: top, the map, the bow camera over the chase
    camera and the polar view; bottom, the time series and the status panels with the
    events log."""
    v = views(vessel_ids, bounds, ranges)
    cameras = rrb.Vertical(v["bow"], v["chase"], row_shares=[1, 1]) if "bow" in v else v["chase"]
    top = [v["map"], cameras] + ([v["polar"]] if "polar" in v else [])
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(*top, column_shares=[4, 3, 3][: len(top)]),
            rrb.Horizontal(v["series"], v["status"], column_shares=[5, 2]),
            row_shares=[11, 9],
        ),
        time_panel(),
        collapse_panels=True,
    )


class Scene:
    """Turns shipsim messages into Rerun log calls on ``stream``.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log; its sinks (file, viewer, server) are the caller's business.
    layout : callable, optional
        ``layout(vessel_ids, bounds, ranges)`` -> the blueprint sent with the drawing
        (default :func:`blueprint`; ``scripts/screenshot-view`` passes one view alone).
    live_lag : float
        Longest wall time a row waits before it is sent, s (:data:`LIVE_LAG`, or
        :data:`LOCKSTEP_LAG` for a lockstep run).
    """

    def __init__(self, stream: rr.RecordingStream, layout=None, live_lag: float = LIVE_LAG):
        self.rec = stream
        self.live_lag = live_lag
        self._layout = layout or blueprint
        self.vessels: dict[str, _Vessel] = {}
        self.logged = 0
        self._rows: dict[str, Rows] = {}
        self._batch_t0: float | None = None
        self._batch_wall = time.monotonic()
        self._now = 0.0
        self._clock: float | None = None
        self._timed = False  # a message with a time has come (before it, nothing sets the clock)
        self._fleet_seen = False
        self._early: list[Message] = []
        self._bounds: tuple[float, float, float, float] | None = None
        self._starts: dict[str, tuple[float, float]] = {}
        self._ranges: dict[str, float] = {}
        self._arrow = 0.0
        self._extent = 0.0
        self._services: dict[str, bool] = {}
        self._handlers = {
            WorldGeometry: self._geometry,
            Fleet: self._fleet,
            Mission: self._mission,
            VesselState: self._state,
            LidarScan: self._scan,
            Guidance: self._guidance,
            Clearance: self._clearance,
            Contact: self._contact,
        }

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
            self._now = msg.stamp  # (the stream's clock is set only for what is logged at once: _log)
            self._timed = True
            if self._batch_t0 is None:
                self._batch_t0 = msg.stamp
            elif msg.stamp - self._batch_t0 >= BATCH_SECONDS or time.monotonic() - self._batch_wall >= self.live_lag:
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
        no message has come for a while, so that a paused run is drawn up to its last step),
        and the track and LiDAR map batches that span :data:`TRACK_SECONDS` by now."""
        for vid, v in self.vessels.items():
            if len(v.track) > 1 and self._now - v.track_t0 >= TRACK_SECONDS:
                self._flush_track(vid, v)
            if v.hits and self._now - v.map_t0 >= TRACK_SECONDS:
                self._flush_map(vid, v)
        for path, rows in self._rows.items():
            rows.send(self.rec, path)
        self._rows = {}
        self._batch_t0 = None  # (the next message starts the next batch: a timer's flush too)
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
            if v.guidance is not None and v.status_t < self._now:  # the panel as the run ended
                v.status_t = self._now
                self._row(f"status/{vid}", self._now, rr.TextDocument, text=[self._status_text(vid, v)])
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
        box = (g.x_min, g.x_max, g.y_min, g.y_max)
        step = draw.nice_step(max(g.x_max - g.x_min, g.y_max - g.y_min))
        lines, anchors, texts = draw.grid_lines(*box, step, label_gap=0.035 * max(g.x_max - g.x_min, g.y_max - g.y_min))
        self._log("map/grid/lines", rr.LineStrips2D(lines, colors=GRID_RGB, radii=-0.75), static=True)
        self._log(
            "map/grid/labels",
            rr.Points2D(anchors, colors=(120, 120, 120), radii=-1.0, labels=texts, show_labels=True),
            static=True,
        )
        self._log("map/obstacles", rr.LineStrips2D(strips, colors=(90, 90, 90), radii=-1.5), static=True)
        corners = np.array([[g.x_min, g.y_min], [g.x_max, g.y_min], [g.x_max, g.y_max], [g.x_min, g.y_max]])
        self._log(
            "map/bounds",
            rr.LineStrips2D([draw.to_map(draw.closed(corners))], colors=(160, 160, 160), radii=-1.0),
            static=True,
        )
        wv, wt = draw.water_plane(*box)
        self._log(
            "world3d/water",
            rr.Mesh3D(
                vertex_positions=wv,
                triangle_indices=wt,
                vertex_normals=[(0, 0, 1)] * 4,
                albedo_factor=(*WATER_RGB, 255),
            ),
            static=True,
        )
        if verts:
            pos, nrm, rgb, idx = draw.flat_shaded(np.vstack(verts), np.vstack(tris), OBSTACLE_RGB)
            self._log(
                "world3d/obstacles",
                rr.Mesh3D(vertex_positions=pos, vertex_normals=nrm, vertex_colors=rgb, triangle_indices=idx),
                static=True,
            )
        self._extent = max(g.x_max - g.x_min, g.y_max - g.y_min)
        self._arrow = ARROW_FRACTION * self._extent
        known = self._bounds is not None
        self._bounds = box
        if self.vessels and not known:  # the layout went out without the map's fit: again, fitted
            self._send_blueprint()

    def _fleet(self, f: Fleet) -> None:
        self._fleet_seen = True
        known = len(self.vessels)
        for i, info in enumerate(f.vessels):
            if info.vessel_id in self.vessels:
                continue
            v = _Vessel(
                index=i,
                color=draw.color_of(i),
                length=info.length,
                beam=info.beam,
                mount=(info.lidar.mount_x, info.lidar.mount_y),
                kind=info.kind,
                outline=draw.closed(hull_outline(info.length, info.beam)),
            )
            self.vessels[info.vessel_id] = v
            self._starts[info.vessel_id] = (info.x, info.y)
            self._ranges[info.vessel_id] = info.lidar.range_max
            self._static_vessel(info.vessel_id, v, info)
        if len(self.vessels) != known:  # a Fleet seen again must not reset the user's layout
            self._send_blueprint()

    def _send_blueprint(self) -> None:
        self.rec.send_blueprint(self._layout(list(self.vessels), self._bounds, self._ranges))

    def _static_vessel(self, vid: str, v: _Vessel, info: VesselInfo) -> None:
        """What a vessel draws once: its 3-D body and bow camera, the style of its lines."""
        verts, tris = draw.hull_body(info.length, info.beam)
        pos, nrm, rgb, idx = draw.flat_shaded(verts, tris, v.color)
        self._log(
            f"world3d/{vid}/hull",
            rr.Mesh3D(vertex_positions=pos, vertex_normals=nrm, vertex_colors=rgb, triangle_indices=idx),
            static=True,
        )
        deck = draw.FREEBOARD_FRACTION * info.beam
        self._log(
            f"world3d/{vid}/bow",
            rr.Transform3D(translation=(0.5 * info.length, 0.0, deck + BOW_EYE_HEIGHT)),
            rr.TransformAxes3D(0.0),
            static=True,
        )
        # the camera's frustum is not drawn (fully transparent): the bow view looks through it
        self._log(
            f"world3d/{vid}/bow",
            rr.Pinhole(
                fov_y=math.radians(BOW_FOV_DEG),
                aspect_ratio=16 / 9,
                camera_xyz=rr.ViewCoordinates.FLU,
                image_plane_distance=0.05,
                color=(*v.color, 0),
                line_width=0.0,
            ),
            static=True,
        )
        back, up = CHASE_BACK * info.length, CHASE_UP * info.length
        self._log(
            f"world3d/{vid}/chase",
            rr.Transform3D(
                translation=(-back, 0.0, up),
                rotation=rr.RotationAxisAngle(axis=(0.0, 1.0, 0.0), degrees=CHASE_PITCH_DEG),
            ),
            rr.TransformAxes3D(0.0),
            static=True,
        )  # (about the port axis: a positive angle looks down)
        self._log(
            f"world3d/{vid}/chase",
            rr.Pinhole(
                fov_y=math.radians(BOW_FOV_DEG),
                aspect_ratio=16 / 9,
                camera_xyz=rr.ViewCoordinates.FLU,
                image_plane_distance=0.05,
                color=(*v.color, 0),
                line_width=0.0,
            ),
            static=True,
        )
        self._log(f"world3d/{vid}", rr.TransformAxes3D(0.0), static=True)
        self._log(
            f"world3d/lidar/{vid}",
            rr.Points3D.from_fields(colors=[draw.shade(v.color, 0.35)], radii=[-2.0]),
            static=True,
        )
        self._log(f"map/{vid}/marker", rr.Points2D.from_fields(colors=[v.color], radii=[-MARKER_UI]), static=True)
        # what does not change from step to step is logged once (static): the rows carry geometry only
        self._log(
            f"polar/{vid}/arrow_labels",
            rr.Points2D.from_fields(
                colors=[v.color, GOAL_RGB, PSI_D_RGB],
                radii=[-2.5],
                labels=["heading", "goal", "psi_d"],
                show_labels=True,
            ),
            static=True,
        )
        self._log(
            f"polar/{vid}/arrows",
            rr.Arrows2D.from_fields(colors=[v.color, GOAL_RGB, PSI_D_RGB], radii=[-2.0]),
            static=True,
        )
        self._log(f"polar/{vid}/rays", rr.LineStrips2D.from_fields(colors=draw.ZONE_COLORS, radii=[0.02]), static=True)
        self._log(f"map/{vid}/hull", rr.LineStrips2D.from_fields(colors=[v.color], radii=[-1.5]), static=True)
        self._log(
            f"map/{vid}/heading",
            rr.Arrows2D.from_fields(colors=[v.color, (*PSI_D_RGB, 200)], radii=[-ARROW_UI]),
            static=True,
        )
        self._log(
            f"map/{vid}/scan",
            rr.LineStrips2D.from_fields(
                colors=[(*draw.tint(v.color, 0.6), 110), (*draw.shade(v.color, 0.2), 150)], radii=[-0.5, -1.0]
            ),
            static=True,
        )
        self._log(f"status/{vid}", rr.TextDocument.from_fields(media_type=rr.MediaType.MARKDOWN), static=True)
        light = draw.tint(v.color, 0.55)
        for path, name, color, width in (
            (f"ts/min_distance/{vid}/ground_truth", f"{vid} ground truth", v.color, 2.0),
            (f"ts/min_distance/{vid}/lidar", f"{vid} LiDAR minimum", light, 1.5),
            (f"ts/heading/{vid}/psi", f"{vid} psi", v.color, 2.0),
            (f"ts/heading/{vid}/psi_d", f"{vid} psi_d", light, 1.5),
            (f"ts/speed/{vid}", f"{vid} SOG", v.color, 2.0),
        ):
            self._log(path, rr.SeriesLines(colors=color, names=name, widths=width), static=True)
        if info.kind == "onrt":
            lines = (
                (f"ts/actuators/{vid}/rudder_deg", f"{vid} rudder (deg)", v.color),
                (f"ts/actuators/{vid}/shaft_rpm", f"{vid} shaft (rpm)", light),
            )
        else:
            lines = (
                (f"ts/actuators/{vid}/port_rpm", f"{vid} port shaft (rpm)", v.color),
                (f"ts/actuators/{vid}/starboard_rpm", f"{vid} starboard shaft (rpm)", light),
            )
        for path, name, color in lines:
            self._log(path, rr.SeriesLines(colors=color, names=name, widths=1.5), static=True)

    def _mission(self, m: Mission) -> None:
        v = self.vessels[m.vessel_id]
        pts = np.asarray(m.waypoints, dtype=float).reshape(-1, 2)
        v.waypoints = len(pts) + 1  # the goal counts
        route = np.vstack([pts, [[m.goal.x, m.goal.y]]])
        base = f"map/{m.vessel_id}"
        self._log(
            f"{base}/route", rr.LineStrips2D([draw.to_map(route)], colors=(*v.color, 110), radii=-1.0), static=True
        )
        self._log(f"{base}/waypoints", rr.Points2D(draw.to_map(pts), colors=v.color, radii=-4.0), static=True)
        self._log(
            f"{base}/goal", rr.Points2D(draw.to_map([[m.goal.x, m.goal.y]]), colors=v.color, radii=-7.0), static=True
        )
        start = self._starts.get(m.vessel_id)
        before = np.vstack([[start[:2]] if start else route[:1], route[:-1]])  # where each point is reached from
        # beside the point by more than the label is wide at the fitted zoom, so that a vessel
        # arriving (within the acceptance radius) is not under it
        at = draw.label_offset(route, before, max(1.5 * m.acceptance_radius, LABEL_FRACTION * self._extent))
        names = [f"WP{i + 1}" for i in range(len(pts))] + [f"goal {m.vessel_id}"]
        self._log(
            f"{base}/labels",
            rr.Points2D(draw.to_map(at), colors=draw.shade(v.color, 0.3), radii=-0.5, labels=names, show_labels=True),
            static=True,
        )
        post = draw.to_enu([[m.goal.x, m.goal.y]])[0]
        self._log(
            f"world3d/goals/{m.vessel_id}",
            rr.LineStrips3D([[post, post + (0.0, 0.0, 4.0)]], colors=v.color, radii=-3.0),
            static=True,
        )
        self._log(
            f"world3d/goals/{m.vessel_id}/top",
            rr.Points3D([post + (0.0, 0.0, 4.0)], colors=v.color, radii=-8.0, labels=[f"goal {m.vessel_id}"]),
            static=True,
        )
        self._log(
            f"{base}/acceptance",
            rr.LineStrips2D(
                [draw.to_map(draw.circle(p, m.acceptance_radius, 36)) for p in route], colors=(*v.color, 90), radii=0.02
            ),
            static=True,
        )

    # -- per step ----------------------------------------------------------------------
    def _state(self, s: VesselState) -> None:
        vid, v = s.vessel_id, self.vessels[s.vessel_id]
        if v.state is not None and (s.stamp, s.seq) == (v.state.stamp, v.state.seq):
            return  # the same state again (a lockstep dynamics repeats one that waited): drawn once
        v.state = s
        v.recent[s.stamp] = s
        if len(v.recent) > 64:
            del v.recent[min(v.recent)]
        self._restarted(vid, v, "state", "dynamics", s.seq)
        base = f"map/{vid}"
        here = np.array([[s.y, -s.x]])  # (draw.to_map of the position)
        self._row(f"{base}/hull", s.stamp, rr.LineStrips2D, strips=[draw.outline_map(v.outline, s.x, s.y, s.psi)])
        self._row(f"{base}/marker", s.stamp, rr.Points2D, positions=here)
        reach = self._arrow_length(v)
        # the heading, and the desired heading in force (the last Guidance's psi_d), when there is one
        angles = [s.psi] if v.guidance is None else [s.psi, v.guidance.psi_d]
        self._row(
            f"{base}/heading",
            s.stamp,
            rr.Arrows2D,
            origins=np.repeat(here, len(angles), axis=0),
            vectors=draw.heading_vectors_map(angles, reach),
        )
        if not v.track:
            v.track_t0 = s.stamp
        v.track.append((s.x, s.y))
        self._row(
            f"world3d/{vid}",
            s.stamp,
            rr.Transform3D,
            translation=[(s.y, s.x, 0.0)],
            quaternion=[draw.yaw_quaternion(s.psi)],
        )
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
            return  # thread): drawn when it comes
        self._draw_scan(vid, v, sc)

    def _draw_scan(self, vid: str, v: _Vessel, sc: LidarScan) -> None:
        """Draw a scan at the pose it was taken from: the newest state not after it."""
        s = v.recent.get(sc.stamp)  # (as a rule the state of the same step)
        if s is None:
            before = [t for t in v.recent if t <= sc.stamp]
            s = v.recent[max(before)] if before else v.state
        origin, hits = scan_hits_world(s.x, s.y, s.psi, sc, v.mount)
        o_map = draw.to_map(origin[None, :])
        h_map = draw.to_map(hits)
        self._row(
            f"map/{vid}/scan",
            sc.stamp,
            rr.LineStrips2D,
            strips=[draw.fan(o_map[0], h_map), draw.circle(o_map[0], sc.range_max)],
        )
        self._row(f"world3d/lidar/{vid}", sc.stamp, rr.Points3D, positions=draw.to_enu(hits, HITS_HEIGHT))
        if len(hits):  # (their new cells are found once per batch, for every scan of it at once)
            if not v.hits:
                v.map_t0 = sc.stamp
            v.hits.append(hits)

    def _guidance(self, g: Guidance) -> None:
        vid, v = g.vessel_id, self.vessels[g.vessel_id]
        self._scalar(f"ts/heading/{vid}/psi", math.degrees(g.psi))
        self._scalar(f"ts/heading/{vid}/psi_d", math.degrees(g.psi_d))
        self._guidance_events(vid, v, g)
        v.guidance = g
        if g.stamp - v.status_t >= STATUS_SECONDS:
            v.status_t = g.stamp
            self._row(f"status/{vid}", g.stamp, rr.TextDocument, text=[self._status_text(vid, v)])
        base = f"polar/{vid}"
        bearings = np.asarray(g.bearings, dtype=float)
        sc = v.scan
        if sc is not None and len(sc.ranges) == len(bearings):
            zones = np.asarray(g.zones, dtype=np.int64)
            r = np.asarray(sc.ranges, dtype=float)
            ends = draw.polar_points(bearings, np.where(np.isfinite(r), np.minimum(r, sc.range_max), sc.range_max))
            fans = [draw.fan(np.zeros(2), ends[zones == z]) for z in range(3)]  # one strip per zone
            self._row(f"{base}/rays", g.stamp, rr.LineStrips2D, strips=fans)
            static = (sc.range_max, g.r_avoid)
            if static != v.polar_static:  # circles and hull change only with the sensor or r_avoid
                v.polar_static = static
                self._polar_static(base, v, sc.range_max, g.r_avoid)
        reach = g.r_avoid * np.array([1.25, 0.8, 1.0])  # three lengths: their tip labels stay apart
        tips = draw.polar_points([0.0, g.psi_goal - g.psi, g.psi_d - g.psi], reach)
        self._row(f"{base}/arrows", g.stamp, rr.Arrows2D, origins=np.zeros((3, 2)), vectors=tips)
        self._row(f"{base}/arrow_labels", g.stamp, rr.Points2D, positions=tips * 1.06)

    def _clearance(self, c: Clearance) -> None:
        if math.isfinite(c.min_clearance):
            self._scalar(f"ts/min_distance/{c.vessel_id}/ground_truth", c.min_clearance)
            v = self.vessels[c.vessel_id]
            v.clearance_min = min(v.clearance_min, c.min_clearance)

    def _contact(self, c: Contact) -> None:
        v = self.vessels[c.vessel_id]
        text = f"{c.vessel_id}: contact {c.event} with {c.other_kind} {c.other_id}, depth {c.depth:.2f} m"
        self._log(f"events/{c.vessel_id}", rr.TextLog(text, level="WARN" if c.event == "begin" else "INFO"))
        if c.event == "begin":
            v.contact_count += 1
            v.contacts.append((c.point.x, c.point.y))
            self._log(
                f"map/{c.vessel_id}/contacts",
                rr.Points2D(draw.to_map(np.array(v.contacts)), colors=(255, 0, 0), radii=0.4),
            )

    def service_liveliness(self, service: str, alive: bool) -> None:
        """A service's liveliness token came or went (the live service passes them on): a
        service that comes back after it went is a restart, logged to ``events/services``."""
        before = self._services.get(service)
        self._services[service] = alive
        if alive and before is False:
            self._log("events/services", rr.TextLog(f"{service}: restarted (alive again)", level="WARN"))
        elif not alive and before:
            self._log("events/services", rr.TextLog(f"{service}: gone", level="WARN"))

    # -- status and events -------------------------------------------------------------
    def _arrow_length(self, v: _Vessel) -> float:
        return max(self._arrow, 3.0 * v.length)

    def _event(self, vid: str, text: str, level: str = "INFO") -> None:
        self._log(f"events/{vid}", rr.TextLog(f"{vid}: {text}", level=level))

    def _restarted(self, vid: str, v: _Vessel, topic: str, service: str, seq: int) -> None:
        """A publisher's counter that starts again (lower than the last one) is a restart."""
        last = v.seq.get(topic)
        v.seq[topic] = seq
        if last is not None and seq < last:
            self._event(vid, f"{service} restarted ({topic} seq {last} -> {seq})", "WARN")

    def _guidance_events(self, vid: str, v: _Vessel, g: Guidance) -> None:
        self._restarted(vid, v, "guidance", "autonomy", g.seq)
        if g.mode != v.mode:
            self._event(vid, f"mode {v.mode or '-'} -> {g.mode}")
            v.mode = g.mode
        last = v.guidance
        if last is not None and g.active_waypoint > last.active_waypoint:
            for k in range(last.active_waypoint, g.active_waypoint):
                self._event(
                    vid,
                    f"waypoint {k + 1} of {v.waypoints or '?'} reached"
                    if k + 1 < (v.waypoints or math.inf)
                    else "goal reached",
                )
        reason = getattr(g, "limit_reason", None)  # Guidance/2 (the governor); None in version 1
        limiting = reason if reason not in (None, "clear") else None
        if limiting != v.limiting:
            if limiting is not None:
                free = getattr(g, "free_range", None)
                limit = getattr(g, "speed_limit", None)
                self._event(
                    vid,
                    f"governor: speed limit {_num(limit, 'm/s')} ({limiting.replace('_', ' ')}"
                    + (f", free range {free:.1f} m)" if free is not None else ")"),
                    "WARN",
                )
            else:
                self._event(vid, "governor: clear (cruise speed)")
            v.limiting = limiting

    def _status_text(self, vid: str, v: _Vessel) -> str:
        """The status panel of one vessel (Markdown)."""
        g, s = v.guidance, v.state
        wp = "-"
        if g is not None:
            k, total = g.active_waypoint, v.waypoints
            if total and k >= total:
                wp = f"all {total} reached"
            else:
                name = "goal" if total and k + 1 == total else f"WP{k + 1}"
                wp = f"{name} ({k + 1} of {total or '?'}), {g.distance_to_waypoint:.1f} m"
        rows = [
            ("time", f"{self._now:.1f} s"),
            ("planner", g.planner if g is not None else "-"),
            ("mode", f"**{g.mode}**" if g is not None else "-"),
            ("active waypoint", wp),
            ("speed", f"{math.hypot(s.u, s.v):.2f} m/s" if s is not None else "-"),
            ("min clearance so far", _num(v.clearance_min, "m") if math.isfinite(v.clearance_min) else "-"),
            ("contacts", str(v.contact_count)),
        ]
        if g is not None and getattr(g, "governor", None):
            reason = getattr(g, "limit_reason", None) or "-"
            rows.append(("governor", f"{_num(getattr(g, 'speed_limit', None), 'm/s')} ({reason.replace('_', ' ')})"))
        head = f"**{vid}** ({v.kind})" if v.kind else f"**{vid}**"
        return "\n".join([head, "", "| | |", "|---|---|", *[f"| {k} | {val} |" for k, val in rows]])

    def _polar_static(self, base: str, v: _Vessel, range_max: float, r_avoid: float) -> None:
        """The polar view's fixed drawing: range, r_avoid and hull, numbered rings, bearing
        ticks every 30 deg and one legend (it changes only with the sensor or r_avoid)."""
        self._log(
            f"{base}/circles",
            rr.LineStrips2D(
                [
                    draw.circle(np.zeros(2), range_max),
                    draw.circle(np.zeros(2), r_avoid),
                    draw.polar_points(*_polar_of_outline(v.length, v.beam)),
                ],
                colors=[(120, 120, 120), R_AVOID_RGB, v.color],
                radii=[-1.5, -2.0, -1.5],
            ),
        )
        rings, anchors, texts = draw.range_rings(range_max)
        self._log(f"{base}/rings", rr.LineStrips2D(rings, colors=(205, 205, 205), radii=-0.75))
        self._log(
            f"{base}/ring_labels",
            rr.Points2D(anchors, colors=(110, 110, 110), radii=-1.0, labels=texts, show_labels=True),
        )
        ticks, anchors, texts = draw.bearing_ticks(range_max)
        self._log(f"{base}/ticks", rr.LineStrips2D(ticks, colors=(90, 90, 90), radii=-1.0))
        self._log(
            f"{base}/tick_labels",
            rr.Points2D(
                anchors,
                colors=(60, 60, 60),
                radii=-0.5,
                labels=[f"{t} deg" if t == "0" else t for t in texts],
                show_labels=True,
            ),
        )
        r_avoid_at = draw.polar_points([math.radians(-135.0)], [r_avoid])
        keys = [
            ("safe", tuple(draw.ZONE_COLORS[0])),
            ("obstacle", tuple(draw.ZONE_COLORS[1])),
            ("extra danger", tuple(draw.ZONE_COLORS[2])),
            ("r_avoid", R_AVOID_RGB),
            ("heading", v.color),
            ("goal bearing", GOAL_RGB),
            ("psi_d", PSI_D_RGB),
        ]
        step = 0.13 * range_max
        corner = np.array([-1.6 * range_max, -1.15 * range_max])  # left of the circle, from its top
        self._log(
            f"{base}/legend",
            rr.Points2D(
                corner + np.column_stack([np.zeros(len(keys)), step * np.arange(len(keys))]),
                colors=[c for _, c in keys],
                radii=-5.0,
                labels=[k for k, _ in keys],
                show_labels=True,
            ),
        )
        self._log(
            f"{base}/r_avoid_label",
            rr.Points2D(
                r_avoid_at, colors=R_AVOID_RGB, radii=-2.0, labels=[f"r_avoid {r_avoid:g} m"], show_labels=True
            ),
        )

    # -- batches -----------------------------------------------------------------------
    def _row(self, path: str, t: float, archetype: type, **fields) -> None:
        """One row (time ``t``) of ``path``: every field a sequence with one entry per
        instance, the same count in each."""
        rows = self._rows.get(path)
        if rows is None:
            rows = self._rows[path] = Rows(archetype)
        rows.add(t, **fields)

    def _log(self, path: str, *entity, static: bool = False) -> None:
        """Log at once; what is not static at the time of the newest message (the stream's
        clock is set here only, when it has moved: rows carry their own times)."""
        if not static and self._timed and self._clock != self._now:
            self.rec.set_time("sim", duration=self._now)
            self._clock = self._now
        self.rec.log(path, *entity, static=static)

    def _scalar(self, path: str, value: float) -> None:
        """One time-series value at the current time (a log call per value would cost most
        of the view's time: it goes out with the other rows)."""
        self._row(path, self._now, rr.Scalars, scalars=[value])

    def _flush_track(self, vid: str, v: _Vessel) -> None:
        if len(v.track) < 2:
            return
        self._log(
            f"map/{vid}/track/{v.track_batch}",
            rr.LineStrips2D([draw.to_map(np.array(v.track))], colors=v.color, radii=-2.0),
        )
        v.track_batch += 1
        v.track = v.track[-1:]  # the next batch starts where this one ended
        v.track_t0 = v.state.stamp if v.state is not None else v.track_t0

    def _flush_map(self, vid: str, v: _Vessel) -> None:
        if not v.hits:
            return
        fresh = draw.new_cells(np.vstack(v.hits), v.cells, MAP_CELL)
        v.hits = []
        if not len(fresh):
            return
        self._log(
            f"map/{vid}/lidar_map/{v.map_batch}",
            rr.Points2D(draw.to_map(fresh), colors=draw.shade(v.color, 0.55), radii=-1.5),
        )
        v.map_batch += 1


def _num(value: float | None, unit: str) -> str:
    return "-" if value is None else f"{value:.2f} {unit}"


def _polar_of_outline(length: float, beam: float) -> tuple[np.ndarray, np.ndarray]:
    """The hull footprint as (bearings, ranges) about the hull centre, closed."""
    o = draw.closed(hull_outline(length, beam))
    return np.arctan2(o[:, 1], o[:, 0]), np.hypot(o[:, 0], o[:, 1])
