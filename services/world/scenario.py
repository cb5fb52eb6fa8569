"""Scenario files: what a user writes by hand, validated, and turned into messages.

May touch: the scenario file and the GeoJSON files it names (relative to it), shapely,
pydantic, tomllib, the vessel registry (kinds, hull sizes). Nothing else: no Zenoh.

A scenario is a TOML file (see ``scenarios/scenario1.toml`` and docs/howto/scenario.md):
obstacles (circle, polygon, rotated rectangle, wall/coastline polyline with a thickness,
GeoJSON import in local metres), vessels (kind, id, start pose and speed, parameter
overrides) each with a mission (waypoints, goal, acceptance radius) and a LiDAR, the
control rate, a time limit and a seed. Angles in the file are degrees (``*_deg``), from
north, clockwise; positions are [north, east] in metres.

Errors come back as :class:`ScenarioError` with one line per problem: file, field path,
what was expected.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import shapely
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from shapely.geometry import LineString, Point, Polygon, shape
from shapely.ops import unary_union

from shipsim.common import geometry as geo
from shipsim.common import vessels
from shipsim.common.keys import ID_PATTERN
from shipsim.common.paramfile import validation_problems
from shipsim.common.messages import CircleObstacle, Fleet, LidarConfig, Mission, Point2, VesselInfo, WorldGeometry

BUILTIN = Path(__file__).parent / "scenarios"
Id = Annotated[str, Field(pattern=ID_PATTERN)]
XY = Annotated[list[float], Field(min_length=2, max_length=2)]


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str()`` has one line per problem."""

    def __init__(self, problems: list[str]) -> None:
        super().__init__("\n".join(problems))
        self.problems = problems


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, use_attribute_docstrings=True)


class CircleSpec(_Model):
    """A circular obstacle."""

    kind: Literal["circle"]
    id: Id
    """Obstacle id, unique in the scenario."""
    center: XY
    """Centre [north, east], m."""
    radius: float = Field(gt=0)
    """Radius, m."""


class PolygonSpec(_Model):
    """A simple polygon obstacle."""

    kind: Literal["polygon"]
    id: Id
    """Obstacle id."""
    vertices: list[XY] = Field(min_length=3, max_length=100_000)
    """Vertices [north, east], m, in order (either direction), not repeating the first."""


class RectangleSpec(_Model):
    """A rotated rectangle (a barge, a pier head, a building)."""

    kind: Literal["rectangle"]
    id: Id
    """Obstacle id."""
    center: XY
    """Centre [north, east], m."""
    length: float = Field(gt=0)
    """Extent along its heading, m."""
    width: float = Field(gt=0)
    """Extent across its heading, m."""
    heading_deg: float = 0.0
    """Direction of its length, degrees from north, clockwise."""


class WallSpec(_Model):
    """A wall or coastline: a polyline with a thickness."""

    kind: Literal["wall"]
    id: Id
    """Obstacle id."""
    points: list[XY] = Field(min_length=2, max_length=100_000)
    """Polyline [north, east], m."""
    thickness: float = Field(gt=0)
    """Thickness, m (the line is its centre)."""


class GeoJsonSpec(_Model):
    """Obstacles imported from a GeoJSON file in local metres (x = north, y = east):
    Polygon and MultiPolygon as they are, LineString and MultiLineString with ``thickness``."""

    kind: Literal["geojson"]
    id: Id
    """Prefix of the ids given to the imported obstacles (``<id>-0``, ``<id>-1``, ...)."""
    file: str
    """GeoJSON file, relative to the scenario file."""
    thickness: float = Field(default=1.0, gt=0)
    """Thickness of imported lines, m."""


ObstacleSpec = Annotated[CircleSpec | PolygonSpec | RectangleSpec | WallSpec | GeoJsonSpec, Field(discriminator="kind")]


class MissionSpec(_Model):
    """Where a vessel must go."""

    waypoints: list[XY] = Field(default_factory=list, max_length=10_000)
    """Waypoints in order [north, east], m."""
    goal: XY
    """Final goal [north, east], m."""
    acceptance_radius: float = Field(default=3.0, gt=0)
    """A waypoint counts as reached within this distance, m."""


class LidarSpec(_Model):
    """A vessel's LiDAR (paper eqs. (10)-(11))."""

    fov_deg: float = Field(default=360.0, gt=0, le=360)
    """Field of view, degrees."""
    resolution_deg: float = Field(default=1.0, gt=0, le=180)
    """Angle between rays R, degrees."""
    range_min: float = Field(default=0.2, ge=0)
    """Shortest range, m."""
    range_max: float = Field(default=40.0, gt=0, le=10_000)
    """Longest range, m."""
    rate_hz: float = Field(default=10.0, gt=0, le=1000)
    """Scan rate in realtime, Hz."""
    mount: XY = Field(default_factory=lambda: [0.0, 0.0])
    """Sensor position on the hull [forward, starboard], m."""
    noise_std: float = Field(default=0.0, ge=0)
    """Gaussian range noise, m."""
    dropout: float = Field(default=0.0, ge=0, lt=1)
    """Probability of no return per ray."""

    @model_validator(mode="after")
    def _whole_number_of_rays(self):
        ratio = self.fov_deg / self.resolution_deg
        if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(
                f"fov_deg {self.fov_deg:g} must be a whole number of resolution_deg {self.resolution_deg:g}"
            )
        if self.range_min >= self.range_max:
            raise ValueError("range_min must be below range_max")
        return self

    def config(self) -> LidarConfig:
        return LidarConfig(
            fov=math.radians(self.fov_deg),
            resolution=math.radians(self.resolution_deg),
            range_min=self.range_min,
            range_max=self.range_max,
            rate=self.rate_hz,
            mount_x=self.mount[0],
            mount_y=self.mount[1],
            noise_std=self.noise_std,
            dropout=self.dropout,
        )


class VesselSpec(_Model):
    """A vessel of the scenario."""

    id: Id
    """Vessel id, unique in the scenario."""
    kind: str = Field(json_schema_extra=lambda schema: schema.update(enum=list(vessels.names())))
    """Vessel model: a registered kind (``shipsim.common.vessels``: onrt, otter, kvlcc2, ...)."""
    start: XY
    """Start position [north, east], m."""
    heading_deg: float = 0.0
    """Start heading, degrees from north, clockwise."""
    speed: float = Field(default=0.0, ge=0, le=20)
    """Start surge speed, m/s."""
    under_way: bool = False
    """Start under way: with the shaft speed that holds ``speed`` in straight running (as a
    target starts); false: the shaft at rest, to be spun up by the pilot (the paper's start)."""
    autonomous: bool = True
    """Driven by the autonomy service (False: by whoever publishes its commands)."""
    params: dict[str, bool | int | float | str] = Field(default_factory=dict)
    """Model parameter overrides by name (as ``shipsim maneuver --set``)."""
    mission: MissionSpec
    """Its mission."""
    lidar: LidarSpec = Field(default_factory=LidarSpec)
    """Its LiDAR."""

    @field_validator("kind")
    @classmethod
    def _registered(cls, kind: str) -> str:
        vessels.get(kind)  # ValueError naming the known kinds
        return kind


class TrafficSpec(_Model):
    """A target ship (docs/traffic.md)."""

    id: Id
    """Vessel id, unique among every vessel of the scenario."""
    kind: str = Field(json_schema_extra=lambda schema: schema.update(enum=list(vessels.names())))
    """Vessel model: a registered kind (onrt, otter, kvlcc2, ...)."""
    start: XY
    """Start position [north, east], m."""
    heading_deg: float = 0.0
    """Start heading (and the course a ``keep`` target holds), degrees from north, clockwise."""
    speed: float = Field(gt=0, le=20)
    """Start and held surge speed, m/s (the dynamics starts it with the shaft that keeps it)."""
    behaviour: Literal["keep", "route", "autonomy"]
    """``keep``: holds course and speed (the Imazu convention); ``route``: follows ``waypoints``
    with its own heading PID, no avoidance; ``autonomy``: piloted by the autonomy like the own
    ship (its ``mission``)."""
    waypoints: list[XY] = Field(default_factory=list, max_length=10_000)
    """``route``: the waypoints in order [north, east], m (after the last it holds its course)."""
    acceptance_radius: float = Field(default=0.0, ge=0)
    """``route``: a waypoint counts as reached within this distance, m (0: one hull length)."""
    mission: MissionSpec | None = None
    """``autonomy``: its mission."""
    params: dict[str, bool | int | float | str] = Field(default_factory=dict)
    """Model parameter overrides by name."""
    lidar: LidarSpec = Field(default_factory=LidarSpec)
    """Its LiDAR (scanned only for ``autonomy`` targets)."""

    @field_validator("kind")
    @classmethod
    def _registered(cls, kind: str) -> str:
        vessels.get(kind)  # ValueError naming the known kinds
        return kind


class AisSpec(_Model):
    """The AIS-like reports the world sends each vessel about the others."""

    enabled: bool = True
    """Whether the world publishes AIS reports at all."""
    range: float = Field(default=0.0, ge=0)
    """Reports reach a vessel within this distance, m (0: 40 own-ship lengths)."""
    interval_scale: float = Field(default=1.0, gt=0)
    """Multiplies every reporting interval (1: ITU-R M.1371 class A, Froude-scaled)."""
    position_noise_std: float = Field(default=0.0, ge=0)
    """Gaussian noise on each reported coordinate, m."""
    speed_noise_std: float = Field(default=0.0, ge=0)
    """Gaussian noise on SOG, m/s."""
    course_noise_std_deg: float = Field(default=0.0, ge=0)
    """Gaussian noise on COG and heading, degrees."""
    dropout: float = Field(default=0.0, ge=0, lt=1)
    """Probability that a due report is lost."""


class AreaSpec(_Model):
    """The area of operation (default: the bounding box of everything plus 20 m)."""

    x_min: float
    """South bound, m."""
    x_max: float
    """North bound, m."""
    y_min: float
    """West bound, m."""
    y_max: float
    """East bound, m."""


class StuckSpec(_Model):
    """When the referee ends a run as ``stuck``: the best distance of an autonomous vessel to
    its active target has not come down by ``improvement`` within ``window``."""

    enabled: bool = True
    """Whether a run can end as ``stuck`` (false: it runs on to its time limit)."""
    improvement: float = Field(default=5.0, gt=0)
    """Progress that counts: the best distance to the active target must shrink by this, m."""
    window: float = Field(default=60.0, gt=0)
    """Within this much simulated time (from the last such progress, or from the start or
    the last target reached), s."""
    encounter_lengths: float = Field(default=10.0, ge=0)
    """While a target ship is within this many own-ship lengths of an own ship, its window
    is paused (it starts again when the encounter is over): giving way is not being stuck."""


class ScenarioFile(_Model):
    """A whole scenario file."""

    name: Id
    """Scenario name."""
    description: str = ""
    """What it tests."""
    seed: int = Field(default=0, ge=0, le=2**63 - 1)
    """Seed of everything random in a run (sensor noise)."""
    time_limit: float = Field(default=600.0, gt=0)
    """Simulated time after which a run ends as a timeout, s."""
    control_hz: float = Field(default=10.0, gt=0, le=1000)
    """Control (and lockstep tick) rate, Hz."""
    area: AreaSpec | None = None
    """Area of operation."""
    stuck: StuckSpec = Field(default_factory=StuckSpec)
    """When a run ends as ``stuck`` (defaults: 5 m of progress within 60 s)."""
    obstacles: list[ObstacleSpec] = Field(default_factory=list, max_length=100_000)
    """Obstacles."""
    vessels: list[VesselSpec] = Field(min_length=1, max_length=1000)
    """Vessels."""
    traffic: list[TrafficSpec] = Field(default_factory=list, max_length=1000)
    """Target ships (keep, route or autonomy)."""
    ais: AisSpec = Field(default_factory=AisSpec)
    """AIS reports (published only when the scenario has traffic)."""


class Scenario:
    """A validated scenario with its obstacles as shapely polygons and circles.

    Attributes
    ----------
    spec : ScenarioFile
        The file's content.
    obstacles : list of (id, shapely geometry or ("circle", x, y, r))
        Every obstacle after import and thickening.
    """

    def __init__(self, spec: ScenarioFile, obstacles: list[tuple[str, object]], path: str) -> None:
        self.imazu: tuple[int, int | None, float | None] | None = None  # (case, seed, start) of a built-in Imazu case
        self.spec = spec
        self.obstacles = obstacles
        self.path = path

    @property
    def name(self) -> str:
        return self.spec.name

    def geometry(self) -> WorldGeometry:
        """The WorldGeometry message."""
        obs = []
        for oid, g in self.obstacles:
            if isinstance(g, tuple):
                obs.append(CircleObstacle(id=oid, center=Point2(x=g[1], y=g[2]), radius=g[3]))
            else:
                obs.append(geo.make_polygon_obstacle(oid, g))
        x_min, x_max, y_min, y_max = self.bounds()
        return WorldGeometry(stamp=0.0, obstacles=obs, x_min=x_min, x_max=x_max, y_min=y_min, y_max=y_max)

    def bounds(self) -> tuple[float, float, float, float]:
        if self.spec.area:
            a = self.spec.area
            return a.x_min, a.x_max, a.y_min, a.y_max
        pts = [v.start for v in self.spec.vessels] + [v.mission.goal for v in self.spec.vessels]
        pts += [w for v in self.spec.vessels for w in v.mission.waypoints]
        pts += [v.start for v in self.spec.traffic] + [w for v in self.spec.traffic for w in v.waypoints]
        for _, g in self.obstacles:
            if isinstance(g, tuple):
                pts += [[g[1] - g[3], g[2] - g[3]], [g[1] + g[3], g[2] + g[3]]]
            else:
                b = g.bounds
                pts += [[b[0], b[1]], [b[2], b[3]]]
        arr = np.array(pts)
        return (
            float(arr[:, 0].min() - 20),
            float(arr[:, 0].max() + 20),
            float(arr[:, 1].min() - 20),
            float(arr[:, 1].max() + 20),
        )

    def shapes(self, quad_segs: int = 64) -> list:
        """Every obstacle as a shapely geometry; circles as inscribed polygons with
        ``quad_segs`` vertices per quarter (coarse ones suit path planning: a path around
        the inscribed polygon is never longer than one around the circle)."""
        return [
            Point(g[1], g[2]).buffer(g[3], quad_segs=quad_segs) if isinstance(g, tuple) else g
            for _, g in self.obstacles
        ]

    def fleet(self) -> Fleet:
        """The Fleet message."""
        fleet = []
        for v in self.spec.vessels:
            kind = vessels.get(v.kind)
            length, beam = kind.length, kind.beam
            fleet.append(
                VesselInfo(
                    vessel_id=v.id,
                    kind=v.kind,
                    length=length,
                    beam=beam,
                    x=v.start[0],
                    y=v.start[1],
                    psi=math.radians(v.heading_deg),
                    u=v.speed,
                    under_way=v.under_way,
                    autonomous=v.autonomous,
                    lidar=v.lidar.config(),
                    overrides=v.params,
                )
            )
        for v in self.spec.traffic:
            kind = vessels.get(v.kind)
            fleet.append(
                VesselInfo(
                    vessel_id=v.id,
                    kind=v.kind,
                    length=kind.length,
                    beam=kind.beam,
                    x=v.start[0],
                    y=v.start[1],
                    psi=math.radians(v.heading_deg),
                    u=v.speed,
                    autonomous=v.behaviour == "autonomy",
                    lidar=v.lidar.config(),
                    overrides=v.params,
                    traffic=v.behaviour,
                )
            )
        return Fleet(
            stamp=0.0,
            scenario=self.spec.name,
            seed=self.spec.seed,
            vessels=fleet,
            control_dt=1.0 / self.spec.control_hz,
            time_limit=self.spec.time_limit,
        )

    def missions(self) -> list[Mission]:
        """One Mission message per vessel."""
        return [
            Mission(
                stamp=0.0,
                vessel_id=v.id,
                waypoints=np.array(v.mission.waypoints, dtype="<f8").reshape(-1, 2),
                goal=Point2(x=v.mission.goal[0], y=v.mission.goal[1]),
                acceptance_radius=v.mission.acceptance_radius,
            )
            for v in self.spec.vessels
        ] + [self._target_mission(v) for v in self.spec.traffic if v.behaviour != "keep"]

    def _target_mission(self, v: TrafficSpec) -> Mission:
        """A route target's waypoints (the last is its goal), or an autonomy target's mission."""
        if v.behaviour == "autonomy":
            m = v.mission
            wps, goal, radius = m.waypoints, m.goal, m.acceptance_radius
        else:
            wps, goal = v.waypoints[:-1], v.waypoints[-1]
            radius = v.acceptance_radius or vessels.get(v.kind).length
        return Mission(
            stamp=0.0,
            vessel_id=v.id,
            waypoints=np.array(wps, dtype="<f8").reshape(-1, 2),
            goal=Point2(x=goal[0], y=goal[1]),
            acceptance_radius=radius,
        )

    @property
    def targets(self) -> list[str]:
        """The target ships' ids."""
        return [v.id for v in self.spec.traffic]

    def ais_reach(self) -> dict[str, float] | None:
        """The AIS range of every vessel that receives reports (those with an autonomy), m:
        the ``[ais]`` range, or 40 of its own lengths; None when the run has no AIS (no
        targets, or ``enabled = false``). The world sends by it; the encounter metrics
        detect by it."""
        ais = self.spec.ais
        if not self.spec.traffic or not ais.enabled:
            return None
        return {v.vessel_id: ais.range or 40.0 * v.length for v in self.fleet().vessels if v.autonomous}

    def with_seed(self, seed: int) -> Scenario:
        """The same scenario with another run seed (``shipsim run --seed``)."""
        spec = self.spec.model_copy(update={"seed": int(seed)})
        out = Scenario(spec, self.obstacles, self.path)
        out.imazu = getattr(self, "imazu", None)
        return out

    def with_kind(self, kind: str) -> Scenario:
        """The same scenario with every autonomous vessel of ``kind`` (``shipsim run --vessel``);
        an Imazu case is rebuilt for that own ship (its distances, speeds and targets scale
        with it)."""
        if self.imazu is not None:
            from . import imazu

            case, seed, start = self.imazu
            return imazu.scenario(case, kind, seed, start)
        spec = self.spec.model_copy(deep=True)
        for v in spec.vessels:
            if v.autonomous and v.kind != kind:
                v.kind = kind
                v.params = {}
        return Scenario(spec, self.obstacles, self.path)


def _rectangle(o: RectangleSpec) -> Polygon:
    h = math.radians(o.heading_deg)
    c, s = math.cos(h), math.sin(h)
    corners = [(a * o.length / 2, b * o.width / 2) for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
    # body (along, across-to-starboard) -> world (north, east)
    return Polygon([(o.center[0] + a * c - b * s, o.center[1] + a * s + b * c) for a, b in corners])


def _thicken(points, thickness: float) -> Polygon:
    return LineString(points).buffer(thickness / 2, cap_style="flat", join_style="mitre", mitre_limit=4.0)


def _import_geojson(
    o: GeoJsonSpec, base: Path, where: str, problems: list[str], files: Mapping[str, str] | None = None
) -> list[tuple[str, object]]:
    path = base / o.file
    try:
        doc = json.loads(files[o.file] if files is not None and o.file in files else path.read_text())
    except FileNotFoundError:
        problems.append(f"{where}.file: {path} does not exist")
        return []
    except (OSError, ValueError) as exc:
        problems.append(f"{where}.file: {path} is not valid GeoJSON ({exc})")
        return []
    features = doc.get("features", [doc]) if isinstance(doc, dict) else []
    out = []
    for i, feat in enumerate(features):
        geom = feat.get("geometry", feat) if isinstance(feat, dict) else None
        try:
            g = shape(geom)
        except Exception as exc:
            problems.append(f"{where}: feature {i} of {path} is not a geometry ({exc})")
            continue
        parts = list(getattr(g, "geoms", [g]))
        for part in parts:
            if part.geom_type == "Polygon":
                poly = Polygon(part.exterior.coords)
            elif part.geom_type == "LineString":
                poly = _thicken(part.coords, o.thickness)
            else:
                problems.append(f"{where}: feature {i} of {path}: {part.geom_type} is not supported")
                continue
            out.append((f"{o.id}-{len(out)}", poly))
    return out


def _build(
    spec: ScenarioFile, base: Path, files: Mapping[str, str] | None = None
) -> tuple[list[tuple[str, object]], list[str]]:
    problems: list[str] = []
    obstacles: list[tuple[str, object]] = []
    for i, o in enumerate(spec.obstacles):
        where = f"obstacles[{i}] ({o.id})"
        if isinstance(o, CircleSpec):
            obstacles.append((o.id, ("circle", o.center[0], o.center[1], o.radius)))
            continue
        if isinstance(o, GeoJsonSpec):
            obstacles.extend(_import_geojson(o, base, where, problems, files))
            continue
        if isinstance(o, PolygonSpec):
            poly = Polygon(o.vertices)
        elif isinstance(o, RectangleSpec):
            poly = _rectangle(o)
        else:
            poly = _thicken(o.points, o.thickness)
        if not poly.is_valid or poly.area <= 0:
            problems.append(f"{where}: not a simple polygon ({shapely.is_valid_reason(poly)})")
            continue
        if poly.geom_type != "Polygon" or len(poly.interiors):
            problems.append(f"{where}: must be one polygon without holes")
            continue
        obstacles.append((o.id, poly))
    ids = [oid for oid, _ in obstacles]
    for dup in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(f"obstacles: id {dup!r} is used more than once")
    vids = [v.id for v in spec.vessels] + [v.id for v in spec.traffic]
    for dup in sorted({x for x in vids if vids.count(x) > 1}):
        problems.append(f"vessels: id {dup!r} is used more than once")
    shapes = [Point(g[1], g[2]).buffer(g[3], quad_segs=32) if isinstance(g, tuple) else g for _, g in obstacles]
    blocked = unary_union(shapes) if shapes else None
    for i, v in enumerate(spec.vessels):
        kind = vessels.get(v.kind)
        if v.autonomous and not kind.autonomous:
            problems.append(
                f"vessels[{i}] ({v.id}).kind: the autonomy has parameters for "
                f"{', '.join(vessels.autonomous_names())} only; set autonomous = false for a {v.kind}"
            )
        length, beam = kind.length, kind.beam
        hull = Polygon(geo.hull_footprint(v.start[0], v.start[1], math.radians(v.heading_deg), length, beam))
        if blocked is not None and hull.intersects(blocked):
            problems.append(f"vessels[{i}] ({v.id}).start: the hull at {v.start} touches an obstacle")
        points = [("goal", v.mission.goal)] + [(f"waypoints[{j}]", w) for j, w in enumerate(v.mission.waypoints)]
        for label, pt in points:
            if blocked is not None and blocked.contains(Point(pt)):
                problems.append(f"vessels[{i}] ({v.id}).mission.{label}: {pt} lies inside an obstacle")
    for i, v in enumerate(spec.traffic):
        where = f"traffic[{i}] ({v.id})"
        kind = vessels.get(v.kind)
        if v.behaviour == "route" and not v.waypoints:
            problems.append(f"{where}.waypoints: a route target needs at least one waypoint")
        if v.behaviour != "route" and v.waypoints:
            problems.append(f"{where}.waypoints: only a route target follows waypoints (behaviour {v.behaviour!r})")
        if v.behaviour == "autonomy":
            if v.mission is None:
                problems.append(f"{where}.mission: an autonomy target needs a mission")
            if not kind.autonomous:
                problems.append(
                    f"{where}.kind: the autonomy has parameters for {', '.join(vessels.autonomous_names())} only; "
                    f"a {v.kind} target can keep or route"
                )
        elif v.mission is not None:
            problems.append(f"{where}.mission: only an autonomy target has a mission (behaviour {v.behaviour!r})")
        hull = Polygon(geo.hull_footprint(v.start[0], v.start[1], math.radians(v.heading_deg), kind.length, kind.beam))
        if blocked is not None and hull.intersects(blocked):
            problems.append(f"{where}.start: the hull at {v.start} touches an obstacle")
        for j, w in enumerate(v.waypoints):
            if blocked is not None and blocked.contains(Point(w)):
                problems.append(f"{where}.waypoints[{j}]: {w} lies inside an obstacle")
    return obstacles, problems


def _format(err: ValidationError, path: str) -> list[str]:
    return [
        line.replace("(check the spelling)", "(check the spelling; see shipsim schema for the format)")
        for line in validation_problems(err, path)
    ]


def parse(
    text: str, path: str = "<scenario>", base: Path | None = None, files: Mapping[str, str] | None = None
) -> Scenario:
    """Validate scenario TOML text; ``base`` is where relative file names resolve, ``files``
    the text of files it names (``{name as written: text}``), used instead of reading them."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"{path}: not valid TOML: {exc}"]) from None
    try:
        spec = ScenarioFile.model_validate(doc)
    except ValidationError as err:
        raise ScenarioError(_format(err, path)) from None
    obstacles, problems = _build(spec, base or Path("."), files)
    if problems:
        raise ScenarioError([p if p.startswith(path) else f"{path}: {p}" for p in problems])
    return Scenario(spec, obstacles, path)


def load(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name (``scenario1``, ``imazu05``) or a scenario file by path."""
    p = Path(name_or_path)
    from . import imazu

    if not p.suffix and not p.exists() and (case := imazu.case_of(p.name)) is not None:
        return imazu.scenario(case)
    if not p.suffix and (BUILTIN / f"{p.name}.toml").exists() and not p.exists():
        p = BUILTIN / f"{p.name}.toml"
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ScenarioError([f"{p}: no such scenario file or built-in scenario (shipsim scenario list)"]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([f"{p}: cannot read ({exc})"]) from None
    return parse(text, str(p), p.parent)


def builtin_names() -> list[str]:
    from . import imazu

    return sorted(f.stem for f in BUILTIN.glob("*.toml")) + imazu.names()


def json_schema() -> dict:
    """JSON Schema of the scenario file format (``shipsim schema``)."""
    s = ScenarioFile.model_json_schema()
    s["title"] = "shipsim scenario file (TOML)"
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **s}
