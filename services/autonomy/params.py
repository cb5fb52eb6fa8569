"""Autonomy parameters per vessel kind (the paper tuned them per vessel): TOML files in
``data/`` named by the vessel registry (:mod:`shipsim.common.vessels`), format:
:mod:`shipsim.common.paramfile`.

May touch: the parameter files, the vessel registry.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, PrivateAttr, model_validator

from shipsim.common import vessels
from shipsim.common.paramfile import ParamsBase, ParamsError
from shipsim.common.paramfile import load as _load

__all__ = ["AutonomyParams", "DATA", "GovernorParams", "MapParams", "ParamsError", "load", "load_governor", "load_map"]

DATA = Path(__file__).parent / "data"


class AutonomyParams(ParamsBase):
    """Planner, heading controller and speed settings of one vessel kind."""

    planner: str = "paper"
    """Planner name (see ``shipsim.services.autonomy.planners``)."""
    r_avoid: float = Field(gt=0)
    """Avoidance distance r_avoid: rays shorter than this are obstacle, m (paper eqs. 12-13)."""
    half_beam: float = Field(gt=0)
    """Half the ship's beam for the extra danger zones, m."""
    margin: float = Field(ge=0)
    """Extra clearance added to the half beam in the danger zones, m."""
    actuation: Literal["rudder", "differential"]
    """rudder: the PID gives the rudder angle (ONRT); differential: it gives a yaw moment
    allocated to two propellers by paper eq. (9) (Otter)."""
    kp: float = Field(ge=0)
    """Proportional gain: rad of rudder, or N m, per rad of heading error."""
    ki: float = Field(ge=0)
    """Integral gain, per rad s."""
    kd: float = Field(ge=0)
    """Derivative gain, per rad/s."""
    output_limit: float = Field(gt=0)
    """PID output limit: rad of rudder, or N m of yaw moment."""
    integral_limit: float = Field(ge=0)
    """Largest integral contribution, same unit as the output."""
    cruise_shaft_speed: float = Field(gt=0)
    """Shaft speed while under way, rad/s (ONRT: 538 rpm = 56.34; Otter: each propeller's base)."""
    cruise_speed: float = Field(gt=0)
    """Nominal speed: the steady straight-ahead surge speed at ``cruise_shaft_speed``, m/s
    (the benchmark's optimal time OT = shortest path / this; checked against the dynamics
    model in tests/test_params.py)."""
    steerage_shaft_speed: float = Field(gt=0)
    """Shaft speed for minimum steerage while the scan is stale, rad/s."""
    thrust_k_pos: float = Field(default=0.01108, gt=0)
    """differential: thrust coefficient ahead per propeller, N/(rad/s)^2 (paper eq. 9 k_1 = k_2)."""
    thrust_k_neg: float = Field(default=0.006445, gt=0)
    """differential: thrust coefficient astern per propeller, N/(rad/s)^2."""
    propeller_y: float = Field(default=0.395, gt=0)
    """differential: lever arm of each propeller, m (l_1 = -y, l_2 = +y)."""
    shaft_speed_min: float = Field(default=-101.7)
    """differential: lowest shaft speed commanded, rad/s."""
    shaft_speed_max: float = Field(default=103.9)
    """Highest shaft speed commanded, rad/s."""
    stale_scan_periods: float = Field(default=3.0, gt=0)
    """A scan older than this many LiDAR periods is stale: hold psi_d at steerage speed."""
    stale_stop_periods: float = Field(default=10.0, gt=0)
    """A scan stale for this many periods stops the vessel."""
    governor: bool = True
    """The safety governor (:mod:`.governor`, not in the paper): speed limited so the vessel
    can stop or turn away within the free range it sees; ``false`` gives the paper's
    algorithm exactly as published."""
    controller: Literal["paper", "smooth"] = "paper"
    """Heading controller: ``paper`` (the exact PID of eqs. 17-18, :mod:`.pid`) or ``smooth``
    (the same gains with a setpoint rate limit, derivative on the filtered measurement and an
    output rate limit, :mod:`.smooth`)."""
    setpoint_rate: float = Field(default=0.5, gt=0)
    """smooth: fastest change of the filtered desired heading, rad/s."""
    derivative_tau: float = Field(default=0.3, gt=0)
    """smooth: time constant of the first-order filter on the measured yaw rate, s."""
    output_rate: float = Field(default=1.0, gt=0)
    """smooth: fastest change of the controller's output, its unit per s (rad/s of rudder, or N m/s)."""
    _kind: str = PrivateAttr(default="")
    """The vessel kind the parameters were loaded for (set by :func:`load`; planners with
    parameters of their own per kind, such as ``map``, find theirs by it)."""

    @property
    def kind(self) -> str:
        """The vessel kind of these parameters ('' when not loaded by :func:`load`)."""
        return self._kind


#: The actuator message kind each actuation drives (checked against the vessel registry).
ACTUATION = {"rudder": "rudder_shaft", "differential": "twin_shaft"}


def load(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> AutonomyParams:
    """Parameters of a vessel kind (its registry entry's autonomy file unless ``path``).

    Raises
    ------
    ParamsError
        If the file or an override is unusable, the kind is unknown or not autonomous, or
        the file's actuation does not drive the kind's actuators.
    """
    try:
        entry = vessels.get(kind)
    except ValueError as exc:
        raise ParamsError(str(exc)) from None
    if path is None and entry.autonomy is None:
        raise ParamsError(
            f"vessel kind {kind!r} is not autonomous (its registry entry names no autonomy "
            f"parameter file; autonomous kinds: {', '.join(vessels.autonomous_names())})"
        )
    path = Path(path) if path else entry.autonomy
    values = _load(kind, AutonomyParams, path, overrides).values
    values._kind = kind
    if ACTUATION[values.actuation] != entry.actuator:
        raise ParamsError(
            f"{path}: actuation {values.actuation!r} drives {ACTUATION[values.actuation]} actuators; "
            f"a {kind} has {entry.actuator}"
        )
    return values


class GovernorParams(ParamsBase):
    """The safety governor of one vessel kind (:mod:`.governor`): its stopping and turning,
    measured on its dynamics model, and the clearances it keeps."""

    speeds: list[float] = Field(min_length=2)
    """Surge speeds of the tables below, m/s, increasing from 0."""
    stop_distances: list[float] = Field(min_length=2)
    """Distance run from each speed until the surge speed is below ``stopped_speed`` with the
    best braking the vessel has, m (measured on the dynamics model)."""
    steady_shafts: list[float] = Field(min_length=2)
    """Shaft speed whose steady surge speed is each speed, rad/s (measured on the model)."""
    stopped_speed: float = Field(ge=0)
    """Surge speed counted as stopped in ``stop_distances``, m/s."""
    turn_advance: float = Field(gt=0)
    """Advance until the heading has changed by 90 deg at full helm from cruise, m (measured)."""
    turn_transfer: float = Field(gt=0)
    """Transfer (distance across the first heading) at the same point, m (measured)."""
    reaction_time: float = Field(gt=0)
    """Time before braking or turning takes hold: a control period and the actuators' lag, s."""
    max_speed: float = Field(gt=0)
    """Cruise speed (the steady speed at the cruise shaft speed), m/s: no limit above it."""
    half_width: float = Field(gt=0)
    """Half width of the corridor the hull sweeps: half the beam and a side margin, m."""
    bow: float = Field(ge=0)
    """Distance from the LiDAR to the bow, m."""
    buffer: float = Field(ge=0)
    """Clearance kept in front of the bow after stopping or turning away, m."""
    creep_speed: float = Field(ge=0)
    """A direction is safe for the governor if the need at this speed plus ``buffer`` fits in
    its free range; with none, the vessel stops, m/s."""
    shaft_rise_rate: float = Field(gt=0)
    """Fastest increase of the governed shaft speed, rad/s per s (a limit that comes and goes
    does not make the shaft chatter; a decrease, to brake, is never delayed)."""
    steerage_shaft: float | None = Field(default=None, ge=0)
    """Lowest governed shaft speed while any bearing is safe, rad/s (None: none). A rudder ship
    with its propeller stopped loses the slipstream over its rudder and with it the turn that
    is its way out; below this it coasts only when boxed in."""
    brake_band: float = Field(default=0.1, gt=0)
    """Overspeed above the limit at which braking is full (astern, or the propeller stopped), m/s."""

    @model_validator(mode="after")
    def _tables(self) -> GovernorParams:
        n = len(self.speeds)
        if len(self.stop_distances) != n or len(self.steady_shafts) != n:
            raise ValueError("speeds, stop_distances and steady_shafts must have the same length")
        if self.speeds[0] != 0 or any(b <= a for a, b in zip(self.speeds, self.speeds[1:])):
            raise ValueError("speeds must start at 0 and increase")
        if any(b < a for a, b in zip(self.stop_distances, self.stop_distances[1:])):
            raise ValueError("stop_distances must not decrease with speed")
        return self


def load_governor(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> GovernorParams:
    """Governor parameters of a vessel kind (its registry entry's governor file unless ``path``).

    Raises
    ------
    ParamsError
        If the file or an override is unusable, or the kind has no governor file.
    """
    if path is None:
        try:
            path = vessels.get(kind).governor
        except ValueError as exc:
            raise ParamsError(str(exc)) from None
        if path is None:
            raise ParamsError(
                f"vessel kind {kind!r} has no governor parameters (its registry entry names no "
                "governor file): run it with the governor off (--governor off, or governor = false "
                "in its autonomy parameters), or measure its stopping and turning into one"
            )
    return _load(kind, GovernorParams, Path(path), overrides).values


class MapParams(ParamsBase):
    """The ``map`` planner of one vessel kind (:mod:`.planners.map`): its occupancy grid, the
    inflation and costs, the hybrid A* search, the path following and its local layer."""

    cell: float = Field(gt=0)
    """Occupancy grid cell, m."""
    grow: float = Field(gt=0)
    """Free margin added around what must fit when the grid grows, m."""
    r_min: float = Field(gt=0)
    """Least clearance of a cell the path may cross at all: half the beam plus the grid's
    quantisation, m."""
    r_hard: float = Field(gt=0)
    """Inflation: half the beam plus the planning margin, m; a path nearer an obstacle costs
    ``w_hard`` per metre more."""
    r_soft: float = Field(gt=0)
    """Clearance beyond which an obstacle adds no cost, m (also the grid's distance reach)."""
    w_soft: float = Field(ge=0)
    """Soft cost factor at ``r_hard`` (quadratic down to 0 at ``r_soft``), per metre run."""
    w_hard: float = Field(ge=0)
    """Extra cost per metre run inside the inflation (between ``r_min`` and ``r_hard``)."""
    field_factor: int = Field(ge=1)
    """The cost-to-go is computed on blocks of this many cells square (each with its cells'
    largest clearance: an optimistic heuristic)."""
    field_moves: Literal[8, 16] = 8
    """Moves of the cost-to-go's graph: the 8 neighbours, or those and the 8 knight moves."""
    stop_factor: float = Field(ge=1)
    """The cost-to-go is searched up to this factor times the start's cost ..."""
    stop_extra: float = Field(ge=0)
    """... plus this, m."""
    r_escape: float = Field(gt=0)
    """Within ``escape_length`` of the start a pose is blocked only nearer than this, m (the
    half beam and a little: a vessel that came nearer than ``r_min`` can still leave)."""
    escape_length: float = Field(ge=0)
    """Path length from the start over which ``r_escape`` applies, m."""
    turn_radius: float = Field(gt=0)
    """Least turning radius of the path, m."""
    curvatures: int = Field(ge=3)
    """Curvatures of the search's arcs, evenly from -1 / turn_radius to +1 / turn_radius (odd: straight included)."""
    step: float = Field(gt=0)
    """Arc length of one expansion, m."""
    substeps: int = Field(ge=1)
    """Poses checked along each arc."""
    headings: int = Field(ge=8)
    """Heading bins of the search's closed set (2 pi / headings each)."""
    node_cell: float = Field(gt=0)
    """Position cell of the search's closed set, m."""
    hull_points: list[float] = Field(min_length=1)
    """Points of the hull checked on each pose, m along the heading from the reference point
    (centre, bow, stern)."""
    w_turn: float = Field(ge=0)
    """Cost of an arc at full curvature, per metre run (prefers straight legs)."""
    w_switch: float = Field(ge=0)
    """Cost of a change of curvature between arcs, m."""
    weight: float = Field(ge=1)
    """Weight of the heuristic (weighted A*)."""
    max_expansions: int = Field(ge=1)
    """Expansions per search before the path ends at the pose nearest by cost-to-go."""
    goal_tol: float = Field(gt=0)
    """The search ends within this distance of the target, m."""
    replan_period: float = Field(gt=0)
    """Re-plan at least this often, s (and at once when the path ahead is blocked, the target
    changes or the vessel is off the path)."""
    check_ahead: float = Field(gt=0)
    """Length of path ahead checked against the map after each scan, m."""
    max_deviation: float = Field(gt=0)
    """Distance from the path beyond which it is planned again, m."""
    lookahead: float = Field(gt=0)
    """Distance along the path of the point steered for, m."""
    local_r_avoid: float = Field(gt=0)
    """r_avoid of the local layer (the paper's cost function, eqs. 12-16, toward the point
    steered for), m."""
    local_margin: float = Field(ge=0)
    """margin of the local layer's extra danger zones (Fig. 6), m."""

    @model_validator(mode="after")
    def _order(self) -> MapParams:
        if not self.r_escape <= self.r_min <= self.r_hard < self.r_soft:
            raise ValueError("need r_escape <= r_min <= r_hard < r_soft")
        if self.curvatures % 2 == 0:
            raise ValueError("curvatures must be odd (straight ahead included)")
        return self


def load_planner(planner: str, model: type[ParamsBase], kind: str, path: str | Path | None = None, overrides=None):
    """Parameters of planner ``planner`` for a vessel kind: ``data/<planner>_<kind>.toml``
    unless ``path``, validated by ``model`` (the ``map`` and ``colreg`` planners').

    Raises
    ------
    ParamsError
        If the file or an override is unusable, or the kind has none.
    """
    if path is None:
        if not kind:
            raise ParamsError(
                f"the {planner} planner needs the vessel kind (autonomy parameters loaded by params.load)"
            )
        path = DATA / f"{planner}_{kind}.toml"
        if not path.exists():
            raise ParamsError(
                f"vessel kind {kind!r} has no {planner} planner parameters ({path.name} in {DATA}): write one "
                f"(see {planner}_otter.toml), or use another planner"
            )
    return _load(kind, model, Path(path), overrides).values


def load_map(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> MapParams:
    """Parameters of the ``map`` planner for a vessel kind (``data/map_<kind>.toml`` unless ``path``).

    Raises
    ------
    ParamsError
        If the file or an override is unusable, or the kind has none.
    """
    return load_planner("map", MapParams, kind, path, overrides)
