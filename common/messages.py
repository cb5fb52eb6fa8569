"""The message contract: one pydantic v2 model per message.

May touch: pydantic, numpy (through :mod:`.arrays`). No Zenoh, no files.

Every payload is a msgpack map with ``schema`` (``shipsim.<Name>/<version>``, written and
checked by :mod:`.codec`), ``stamp`` (simulation time, s), ``seq`` (per-publisher message
counter) and the message's own fields. SI units throughout, angles in radians; the world
frame is NED (x north, y east, z down; heading psi from north, clockwise) and the body frame
x forward, y starboard, z down (docs/concepts/frames.md).

Models are strict: no string-to-number coercion, no extra fields, no NaN, no Inf unless a
field says so. Every number a service uses is range-checked here, so a payload that decodes
carries nothing a service cannot compute with: stamps within MCAP's time range
(:data:`MAX_STAMP`), positions within :data:`MAX_DISTANCE` of the origin, speeds, rates and
angles within bounds no vessel reaches, sizes and counts bounded. Use :data:`REGISTRY` to map
a schema name to its model.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StringConstraints, model_serializer, model_validator

from .arrays import ndarray_field
from .keys import ID_PATTERN

#: Largest stamp or simulation time, s. MCAP records times as unsigned 64-bit nanoseconds
#: (MCAP specification, Message record: ``log_time``, ``publish_time`` uint64: stamp * 1e9
#: <= 2^64 - 1, about 1.84e10 s) and Rerun as signed 64-bit nanoseconds (rerun-sdk 0.41
#: ``set_time(duration=)`` hands ``set_time_duration_nanos`` an i64: a stamp of 1.8e10 s
#: crashed the viewer with OverflowError in the schema fuzz), so the tighter of the two,
#: 2^63 - 1 ns, rounded down: 9.2e9 s (290 years).
MAX_STAMP = 9.2e9
#: Largest distance from the origin of the run's local NED frame, m (10 000 km: a quarter of
#: the Earth's circumference; beyond it a flat local frame means nothing).
MAX_DISTANCE = 1e7
#: Largest linear speed, m/s, and angular rate, rad/s, a message may carry (no vessel comes
#: near; a diverging model is caught well before values stop being computable).
MAX_SPEED = 1e3
MAX_RATE = 1e3
#: Largest absolute angle, rad (headings are wrapped to (-pi, pi]; inputs such as a
#: scenario's start heading may be any turn count within this).
MAX_ANGLE = 1e3
#: Largest hull or sensor size, m.
MAX_SIZE = 1e4

Stamp = Annotated[float, Field(ge=0.0, le=MAX_STAMP)]
Coordinate = Annotated[float, Field(ge=-MAX_DISTANCE, le=MAX_DISTANCE)]
Angle = Annotated[float, Field(ge=-MAX_ANGLE, le=MAX_ANGLE)]
Speed = Annotated[float, Field(ge=-MAX_SPEED, le=MAX_SPEED)]
Rate = Annotated[float, Field(ge=-MAX_RATE, le=MAX_RATE)]
Id = Annotated[str, StringConstraints(pattern=ID_PATTERN)]
ShortText = Annotated[str, StringConstraints(max_length=200)]
UInt64 = Annotated[int, Field(ge=0, le=2**64 - 1)]
Count = Annotated[int, Field(ge=0, le=2**63 - 1)]


class _Strict(BaseModel):
    """Shared configuration: strict types, extra fields rejected, finite floats, immutable."""

    model_config = ConfigDict(
        strict=True,
        extra="forbid",
        allow_inf_nan=False,
        frozen=True,
        arbitrary_types_allowed=True,
        use_attribute_docstrings=True,
    )

    def __eq__(self, other: object) -> bool:  # arrays compare by value
        if type(other) is not type(self):
            return NotImplemented
        return all(_equal(getattr(self, f), getattr(other, f)) for f in type(self).model_fields)

    __hash__ = None  # type: ignore[assignment]


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(np.array_equal(a, b))
        )
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b


class Message(_Strict):
    """Base of every message: the header fields."""

    SCHEMA: ClassVar[str] = ""
    #: Older schema versions this model also decodes (see :class:`Guidance`).
    COMPATIBLE: ClassVar[tuple[str, ...]] = ()

    def schema_name(self) -> str:
        """The schema this message is encoded with (:attr:`SCHEMA`, unless the message says
        an older version carries it byte for byte)."""
        return self.SCHEMA

    stamp: Stamp
    """Simulation time of the content, s (lockstep: the tick's t; realtime: since run start);
    at most :data:`MAX_STAMP`."""
    seq: UInt64 = 0
    """Per-publisher message counter, starts at 0."""


# --------------------------------------------------------------------------- clock


class Tick(Message):
    """Lockstep clock tick k: participants compute steps k .. ``through``, then report
    StepDone for ``through`` (a window of several steps costs one tick and one done each)."""

    SCHEMA: ClassVar[str] = "shipsim.Tick/1"
    step: Count
    """Step index k, from 0."""
    t: Stamp
    """Simulation time t_k at the start of the step, s."""
    dt: float = Field(gt=0.0, le=3600.0)
    """Control period: the step covers [t_k, t_k + dt), s."""
    final: bool = False
    """The window ends with the last step of the run: nothing is to be worked ahead after it."""
    through: Count | None = None
    """Last step of the window this tick grants (None: step k alone). Within it every
    participant goes from step to step on its inputs alone (their stamps), without ticks."""

    @model_serializer(mode="wrap")
    def _no_window_no_field(self, handler):
        return self.wire_trim(handler(self))

    def wire_trim(self, out: dict) -> dict:
        """A single-step tick is encoded without ``through``: byte for byte the Tick/1 of
        before windows, so a participant that predates them decodes it (with
        ``extra="forbid"`` it would reject the field). (The serializer's, and the codec's
        fast path's: :mod:`.wiredump`.)"""
        if out.get("through", 0) is None:
            del out["through"]
        return out

    @model_validator(mode="after")
    def _window(self) -> Tick:
        if self.through is not None and self.through < self.step:
            raise ValueError(f"through = {self.through} precedes step = {self.step}")
        return self

    @property
    def last(self) -> int:
        """The window's last step (``through``, or ``step`` for a single-step tick)."""
        return self.step if self.through is None else self.through


class StepDone(Message):
    """A participant finished lockstep step ``step`` (published on its own done key)."""

    SCHEMA: ClassVar[str] = "shipsim.StepDone/1"
    service: Id
    """Name of the participant that is done."""
    step: Count
    """Step index it finished."""


# --------------------------------------------------------------------------- actuators


class _Actuators(_Strict):
    """What the actuator messages share."""

    def values(self) -> dict[str, float]:
        """The actuator values by field name, without ``kind`` (as ``model_dump(exclude={"kind"})``)."""
        return {name: value for name, value in self.__dict__.items() if name != "kind"}


class RudderShaft(_Actuators):
    """Rudder-and-propeller actuators of an MMG ship (ONRT, KVLCC2), twin units lumped.

    Positive rudder angle turns the ship to starboard (psi increasing).
    """

    kind: Literal["rudder_shaft"] = "rudder_shaft"
    rudder_angle: float = Field(ge=-np.pi, le=np.pi)
    """Rudder angle, rad, positive turns to starboard."""
    shaft_speed: float = Field(ge=-1e4, le=1e4)
    """Propeller shaft speed, rad/s (n = shaft_speed / 2 pi rev/s; 538 rpm = 56.34 rad/s)."""


class TwinShaft(_Actuators):
    """Two independently driven propellers, no rudder (Otter USV)."""

    kind: Literal["twin_shaft"] = "twin_shaft"
    shaft_speed_port: float = Field(ge=-1e4, le=1e4)
    """Port propeller shaft speed, rad/s."""
    shaft_speed_starboard: float = Field(ge=-1e4, le=1e4)
    """Starboard propeller shaft speed, rad/s."""


Actuators = Annotated[RudderShaft | TwinShaft, Field(discriminator="kind")]
#: Actuator kind tag -> its message (the vessel registry names a kind's tag).
ACTUATOR_MESSAGES: dict[str, type[RudderShaft] | type[TwinShaft]] = {
    "rudder_shaft": RudderShaft,
    "twin_shaft": TwinShaft,
}


def actuators(kind: str, values: dict[str, float]) -> RudderShaft | TwinShaft:
    """The actuator message of kind ``kind`` (``rudder_shaft``, ``twin_shaft``) with ``values``
    by field name, validated."""
    return ACTUATOR_MESSAGES[kind](**values)


class ActuatorCommand(Message):
    """Command to one vessel's actuators (autonomy, joystick or hardware -> dynamics).

    Values beyond the vessel's physical range are saturated by the dynamics (and counted).
    """

    SCHEMA: ClassVar[str] = "shipsim.ActuatorCommand/1"
    vessel_id: Id
    """Vessel the command is for."""
    actuators: Actuators
    """Commanded actuator values; the kind must match the vessel's actuators."""


class VesselState(Message):
    """Pose eta = (x, y, z, phi, theta, psi) in NED, velocity nu = (u, v, w, p, q, r) in the
    body frame, and the actual actuator states. DOFs a model lacks are 0."""

    SCHEMA: ClassVar[str] = "shipsim.VesselState/1"
    vessel_id: Id
    """Vessel this state belongs to."""
    kind: Id
    """Vessel model, e.g. ``onrt``, ``otter``, ``kvlcc2``."""
    x: Coordinate
    """North position, m."""
    y: Coordinate
    """East position, m."""
    z: Coordinate = 0.0
    """Down position (heave), m."""
    phi: Angle = 0.0
    """Roll angle, rad."""
    theta: Angle = 0.0
    """Pitch angle, rad."""
    psi: Angle
    """Heading from north, clockwise, rad, wrapped to (-pi, pi]."""
    u: Speed = 0.0
    """Surge velocity, m/s."""
    v: Speed = 0.0
    """Sway velocity (to starboard), m/s."""
    w: Speed = 0.0
    """Heave velocity (down), m/s."""
    p: Rate = 0.0
    """Roll rate, rad/s."""
    q: Rate = 0.0
    """Pitch rate, rad/s."""
    r: Rate = 0.0
    """Yaw rate, rad/s."""
    actuators: Actuators
    """Actual actuator states (after servo, lag and saturation)."""


# --------------------------------------------------------------------------- sensing


class LidarScan(Message):
    """A 2-D LiDAR scan, LaserScan-like (paper eqs. (10)-(11)).

    Ray k points at bearing ``angle_first + k * angle_increment`` in the body frame, from the
    bow, positive to starboard; ``angle_first`` = fov/2 and ``angle_increment`` = -R. A ray
    with no return is +inf; NaN is never valid.
    """

    SCHEMA: ClassVar[str] = "shipsim.LidarScan/1"
    vessel_id: Id
    """Vessel carrying the sensor."""
    angle_first: float = Field(ge=-2 * np.pi, le=2 * np.pi)
    """Bearing of ray 0 in the body frame, rad (fov/2)."""
    angle_increment: float = Field(ge=-2 * np.pi, le=2 * np.pi)
    """Bearing step between rays, rad (-R: rays sweep from starboard-positive down)."""
    range_min: float = Field(ge=0.0, le=MAX_DISTANCE)
    """Shortest range the sensor reports, m."""
    range_max: float = Field(gt=0.0, le=MAX_DISTANCE)
    """Longest range the sensor reports, m; farther or no return is +inf."""
    ranges: ndarray_field(("<f4", "<f8"), (None,), min_elements=1, max_elements=100_000, allow_inf=True)
    """Range per ray, m; +inf where a ray has no return. At least one ray (an empty scan
    crashed the autonomy's planner in the schema fuzz)."""


# --------------------------------------------------------------------------- world


class Point2(_Strict):
    """A point in the horizontal plane of the world frame."""

    x: Coordinate
    """North, m."""
    y: Coordinate
    """East, m."""


class Mission(Message):
    """Waypoints and final goal of one vessel (world -> autonomy)."""

    SCHEMA: ClassVar[str] = "shipsim.Mission/1"
    vessel_id: Id
    """Vessel the mission is for."""
    waypoints: ndarray_field(("<f8",), (None, 2), max_elements=20_000, max_abs=MAX_DISTANCE)
    """Intermediate waypoints in order, rows (x north, y east), m; may be empty."""
    goal: Point2
    """Final goal, m."""
    acceptance_radius: float = Field(gt=0.0, le=MAX_DISTANCE)
    """A waypoint counts as reached within this distance, m."""


class PolygonObstacle(_Strict):
    """A simple polygon obstacle (walls and coastlines arrive already thickened)."""

    shape: Literal["polygon"] = "polygon"
    id: Id
    """Obstacle id, unique within the world."""
    vertices: ndarray_field(("<f8",), (None, 2), min_elements=6, max_elements=200_000, max_abs=MAX_DISTANCE)
    """Exterior ring, rows (x north, y east), m, without repeating the first vertex; at
    least three vertices."""


class CircleObstacle(_Strict):
    """A circular obstacle (kept exact for the LiDAR)."""

    shape: Literal["circle"] = "circle"
    id: Id
    """Obstacle id, unique within the world."""
    center: Point2
    """Centre, m."""
    radius: float = Field(gt=0.0, le=MAX_DISTANCE)
    """Radius, m."""


Obstacle = Annotated[PolygonObstacle | CircleObstacle, Field(discriminator="shape")]


class WorldGeometry(Message):
    """The static obstacles of the world and its bounds (world queryable, published once)."""

    SCHEMA: ClassVar[str] = "shipsim.WorldGeometry/1"
    obstacles: list[Obstacle] = Field(max_length=100_000)
    """All obstacles."""
    x_min: Coordinate
    """Southern bound of the area, m."""
    x_max: Coordinate
    """Northern bound of the area, m."""
    y_min: Coordinate
    """Western bound of the area, m."""
    y_max: Coordinate
    """Eastern bound of the area, m."""


class Clearance(Message):
    """Ground-truth clearance of one vessel's hull footprint (world -> all)."""

    SCHEMA: ClassVar[str] = "shipsim.Clearance/1"
    vessel_id: Id
    """Vessel judged."""
    min_clearance: float = Field(ge=0.0, allow_inf_nan=True)
    """Distance from the hull footprint to the nearest obstacle or vessel, m (0 in contact,
    +inf when there is nothing)."""
    nearest_id: Annotated[str, StringConstraints(max_length=64)] = ""
    """Id of the nearest obstacle or vessel, empty when there is none."""
    in_contact: bool = False
    """True while the footprint touches or overlaps something."""
    contacts: Count = 0
    """Number of contact events of this vessel so far."""


class Contact(Message):
    """A contact event: the hull footprint began or ended touching something (world -> all)."""

    SCHEMA: ClassVar[str] = "shipsim.Contact/1"
    vessel_id: Id
    """Vessel in contact."""
    other_id: Id
    """Obstacle or vessel touched."""
    other_kind: Literal["obstacle", "vessel"]
    """What was touched."""
    event: Literal["begin", "end"]
    """Whether contact begins or ends."""
    point: Point2
    """A point of the contact (on the footprint), m."""
    depth: float = Field(ge=0.0, le=MAX_DISTANCE)
    """Penetration depth, m (0 when merely touching or at the end)."""


class LidarConfig(_Strict):
    """A vessel's 2-D LiDAR (paper eqs. (10)-(11)): ray k at bearing fov/2 - k R."""

    fov: float = Field(default=2 * np.pi, gt=0.0, le=2 * np.pi)
    """Field of view, rad (2 pi: a full turn)."""
    resolution: float = Field(default=np.pi / 180, gt=0.0, le=np.pi)
    """Angle between rays R, rad."""
    range_min: float = Field(default=0.2, ge=0.0, le=10_000.0)
    """Shortest range, m; nearer returns read -inf (too close, as REP 117)."""
    range_max: float = Field(default=40.0, gt=0.0, le=10_000.0)
    """Longest range, m; farther or no return reads +inf."""
    rate: float = Field(default=10.0, gt=0.0, le=1000.0)
    """Scan rate in realtime, Hz (lockstep: one scan per tick)."""
    mount_x: float = Field(default=0.0, ge=-MAX_SIZE, le=MAX_SIZE)
    """Sensor position forward of the body origin, m."""
    mount_y: float = Field(default=0.0, ge=-MAX_SIZE, le=MAX_SIZE)
    """Sensor position to starboard of the body origin, m."""
    noise_std: float = Field(default=0.0, ge=0.0, le=MAX_SIZE)
    """Standard deviation of Gaussian range noise, m (0: exact)."""
    dropout: float = Field(default=0.0, ge=0.0, lt=1.0)
    """Probability that a ray returns nothing (+inf)."""


class VesselInfo(_Strict):
    """One vessel of a scenario as the world announces it."""

    vessel_id: Id
    """Vessel id."""
    kind: Id
    """Vessel model: ``onrt``, ``otter``, ``kvlcc2``."""
    length: float = Field(gt=0.0, le=MAX_SIZE)
    """Hull length for the footprint, m."""
    beam: float = Field(gt=0.0, le=MAX_SIZE)
    """Hull beam for the footprint, m."""
    x: Coordinate
    """Start north, m."""
    y: Coordinate
    """Start east, m."""
    psi: Angle
    """Start heading, rad."""
    u: Speed = 0.0
    """Start surge speed, m/s."""
    autonomous: bool = True
    """Driven by the autonomy (else by whoever publishes its commands)."""
    lidar: LidarConfig
    """Its LiDAR."""
    overrides: dict[Annotated[str, StringConstraints(max_length=64)], bool | int | float | ShortText] = Field(
        default_factory=dict, max_length=256
    )
    """Model parameter overrides by name (as ``shipsim maneuver --set``)."""
    traffic: Literal["keep", "route", "autonomy"] | None = None
    """A target ship's behaviour (docs/traffic.md): ``keep`` (holds
    course and speed) and ``route`` (its waypoints, no avoidance) are piloted by the traffic
    service, ``autonomy`` by the autonomy like an own ship; None: not a target (added within
    version 1 and left out of the payload when None, so a fleet without targets is encoded
    byte for byte as before)."""
    under_way: bool = False
    """Starts under way: with the shaft speed that holds ``u`` in straight running, as every
    target does (False: the shaft at rest, the paper's start; added within version 1 and left
    out of the payload when False)."""

    @model_serializer(mode="wrap")
    def _without_unset_traffic(self, handler):
        return self.wire_trim(handler(self))

    def wire_trim(self, out: dict) -> dict:
        """No ``traffic`` in the payload when it is None, no ``under_way`` when False (see the fields)."""
        if self.traffic is None:
            del out["traffic"]
        if not self.under_way:
            del out["under_way"]
        return out


class Fleet(Message):
    """Every vessel of the run with its start state and sensor (world -> dynamics, lidar)."""

    SCHEMA: ClassVar[str] = "shipsim.Fleet/1"
    scenario: ShortText
    """Scenario name."""
    seed: UInt64
    """Run seed (sensor noise and everything random derive from it)."""
    vessels: list[VesselInfo] = Field(max_length=1000)
    """The vessels."""
    control_dt: float = Field(default=0.1, gt=0.0, le=60.0)
    """Control (lockstep tick) period of the scenario, s."""
    time_limit: float = Field(default=600.0, gt=0.0, le=MAX_STAMP)
    """Simulated time after which a run ends as a timeout, s."""


class Verdict(Message):
    """The world's judgement of one step: the run goes on, or it ends here and why (world -> all).

    Lockstep: one per step, stamped t_k, for the whole fleet; the dynamics integrates step k
    only after the verdict ``running`` for it, so the end is a definite step and nothing is
    stamped after it. Realtime: one per judged state.
    """

    SCHEMA: ClassVar[str] = "shipsim.Verdict/1"
    step: Count | None = None
    """Lockstep step index k (None in realtime)."""
    outcome: Literal["running", "completed", "collision", "stuck", "timeout"]
    """running: the run goes on; completed: every autonomous vessel's mission is done;
    collision: a contact began; stuck: an autonomous vessel made no progress toward its
    active target for the scenario's stuck window (added within version 1: every payload
    written before still decodes); timeout: the time limit is reached."""
    decided_by: Annotated[str, StringConstraints(max_length=64)] = ""
    """The vessel whose contact or arrival decided it, empty otherwise."""
    reason: ShortText = ""
    """One line: what ended the run."""
    waypoints_reached: Count = 0
    """Targets (waypoints and goals) reached so far by every autonomous vessel together."""


class AisReport(Message):
    """One AIS-like position report of a vessel as another vessel receives it (world ->
    autonomy): on ``vessel/<receiver>/ais``, at class-A reporting intervals by speed scaled
    with the vessel (docs/traffic.md), within the AIS range, with
    the scenario's noise and dropout. ``vessel_id`` is the receiver, ``source_id`` the vessel
    reporting."""

    SCHEMA: ClassVar[str] = "shipsim.AisReport/1"
    vessel_id: Id
    """The receiving vessel (whose key it travels on)."""
    source_id: Id
    """The reporting vessel (AIS's MMSI in spirit)."""
    x: Coordinate
    """Reported position north, m."""
    y: Coordinate
    """Reported position east, m."""
    sog: float = Field(ge=0.0, le=MAX_SPEED)
    """Speed over ground, m/s."""
    cog: float = Field(ge=-4.0, le=4.0)
    """Course over ground, rad from north, clockwise, in (-pi, pi]."""
    heading: float = Field(ge=-4.0, le=4.0)
    """True heading, rad from north, clockwise, in (-pi, pi]."""
    length: float = Field(gt=0.0, le=MAX_SIZE)
    """Hull length, m."""
    beam: float = Field(gt=0.0, le=MAX_SIZE)
    """Hull beam, m."""


# --------------------------------------------------------------------------- autonomy


class Guidance(Message):
    """What the planner decided in one step and why (autonomy -> viewer, recorder).

    The arrays are per LiDAR bearing of the scan the decision used.
    """

    SCHEMA: ClassVar[str] = "shipsim.Guidance/2"
    #: Older versions this model decodes (their fields are a subset; the new ones default to None).
    COMPATIBLE: ClassVar[tuple[str, ...]] = ("shipsim.Guidance/1",)
    vessel_id: Id
    """Vessel guided."""
    planner: Id
    """Planner name, e.g. ``paper``."""
    mode: Literal["goal", "avoid", "hold", "stop", "complete", "setpoint"]
    """goal: heading straight to the goal; avoid: steering by the cost function; hold:
    stale scan, holding psi_d; stop: stopped (stale scan or no state); complete: mission done;
    setpoint: following outside speed and yaw-rate set-points (no planner)."""
    psi: Angle
    """Current heading, rad."""
    psi_goal: Angle
    """Bearing from the vessel to the active waypoint, world frame, rad."""
    psi_d: Angle
    """Desired heading chosen, rad."""
    active_waypoint: Count
    """Index of the active waypoint (the goal is index = number of waypoints)."""
    distance_to_waypoint: float = Field(ge=0.0, le=4 * MAX_DISTANCE)
    """Distance to the active waypoint, m."""
    r_avoid: float = Field(gt=0.0, le=MAX_DISTANCE)
    """Avoidance radius in use, m."""
    bearings: ndarray_field(("<f4", "<f8"), (None,), max_elements=100_000)
    """Body-frame bearing of each ray, rad."""
    zones: ndarray_field(("|u1",), (None,), max_elements=100_000)
    """Zone per bearing: 0 safe, 1 obstacle, 2 extra danger (ez+ / ez-)."""
    costs: ndarray_field(("<f4", "<f8"), (None,), max_elements=100_000, allow_inf=True)
    """Total cost C_T per bearing; +inf where the bearing is not safe."""
    # Version 2: the layers beside the paper's algorithm. With all of them None (the paper's
    # planner, no governor, the paper's PID) the message is encoded as version 1, byte for byte.
    governor: bool | None = None
    """Whether the safety governor is on (None: a version-1 message, no governor)."""
    controller: Literal["paper", "smooth"] | None = None
    """Heading controller: ``paper`` (eqs. 17-18) or ``smooth`` (None: a version-1 message, ``paper``)."""
    speed_limit: float | None = Field(default=None, ge=0.0, le=MAX_SPEED)
    """The governor's speed limit this step, m/s (None: governor off, or no scan to judge by)."""
    limit_reason: Literal["clear", "range_ahead", "range_desired", "no_safe_bearing"] | None = None
    """Why: ``clear`` (not limiting: the cruise speed), ``range_ahead`` / ``range_desired`` (the
    free range along the heading / the desired heading is short), ``no_safe_bearing`` (stop)."""
    free_range: float | None = Field(default=None, ge=0.0, le=MAX_DISTANCE)
    """The free range that set the limit, m (None: nothing seen in the corridor, or governor off)."""

    @model_serializer(mode="wrap")
    def _version_one_without_layers(self, handler):
        return self.wire_trim(handler(self))

    def wire_trim(self, out: dict) -> dict:
        """A message that uses no version-2 field goes out as version 1, without them."""
        if self.schema_name() != self.SCHEMA:
            for name in _GUIDANCE_V2:
                del out[name]
        return out

    def schema_name(self) -> str:
        """``shipsim.Guidance/1`` for a message that uses no version-2 field, else version 2."""
        return self.SCHEMA if any(getattr(self, n) is not None for n in _GUIDANCE_V2) else self.COMPATIBLE[0]


_GUIDANCE_V2 = ("governor", "controller", "speed_limit", "limit_reason", "free_range")


class SetPoint(Message):
    """Speed and yaw-rate set-points for a vessel whose autonomy runs in set-point mode (its
    PID and allocation, no planner): from an outside controller, such as a ROS 2 node's
    ``geometry_msgs/Twist`` on ``/<vid>/cmd_vel`` through the ``ros2`` service."""

    SCHEMA: ClassVar[str] = "shipsim.SetPoint/1"
    vessel_id: Id
    """Vessel to drive."""
    speed: Speed
    """Surge speed set-point, m/s (body x, forward)."""
    yaw_rate: Rate
    """Yaw-rate set-point, rad/s, positive clockwise seen from above (NED z down: to
    starboard); a ROS ``angular.z`` (counter-clockwise, FLU z up) is its negative."""


# --------------------------------------------------------------------------- services


class Health(Message):
    """A service's health (reply of its health queryable)."""

    SCHEMA: ClassVar[str] = "shipsim.Health/1"
    service: Id
    """Service name."""
    state: Literal["starting", "ok", "degraded", "failsafe", "stopping", "error"]
    """Overall state."""
    pid: Count
    """Operating-system process id."""
    uptime: float = Field(ge=0.0, le=MAX_STAMP)
    """Wall-clock time since the service started, s."""
    received: Count
    """Valid messages received."""
    rejected: Count
    """Payloads rejected (malformed, wrong schema, failed validation)."""
    published: Count
    """Messages published."""
    dropped: Count = 0
    """Valid messages dropped because a local queue was full."""
    last_error: Annotated[str, StringConstraints(max_length=2000)] = ""
    """The most recent rejection or error, empty if none."""
    details: dict[Annotated[str, StringConstraints(max_length=100)], bool | int | float | ShortText] = Field(
        default_factory=dict, max_length=4096
    )
    """Service-specific counters and flags (e.g. ``failsafe``, ``saturated``)."""


#: Every message, by schema name. The codec only decodes what is listed here.
MESSAGES: tuple[type[Message], ...] = (
    Tick,
    StepDone,
    VesselState,
    ActuatorCommand,
    LidarScan,
    Mission,
    WorldGeometry,
    Fleet,
    Guidance,
    SetPoint,
    Clearance,
    Contact,
    Verdict,
    Health,
    AisReport,
)
#: The messages the world serves (queryable, published once), in the order of
#: :func:`shipsim.common.keys.served_any`.
SERVED_MESSAGES: tuple[type[Message], ...] = (WorldGeometry, Fleet, Mission)
REGISTRY: dict[str, type[Message]] = {m.SCHEMA: m for m in MESSAGES}
#: Older schema names each model still decodes (see :attr:`Message.COMPATIBLE`).
COMPATIBLE: dict[str, type[Message]] = {old: m for m in MESSAGES for old in m.COMPATIBLE}
