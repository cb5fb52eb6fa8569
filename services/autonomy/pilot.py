"""One vessel's autonomy, transport-free: waypoints -> planner -> heading PID -> actuators.

May touch: the planner, PID, waypoint and control modules. Pure: the service feeds it the
vessel's state and scan and publishes what it returns.

Layers beside the paper's (docs/autonomy/index.md): the safety governor (:mod:`.governor`, on
unless ``governor = false``) limits the shaft speed to what the free range allows, and the
heading controller is the paper's PID (:mod:`.pid`) or the smoothed one (:mod:`.smooth`).

Safety (docs/autonomy/index.md, "The chain, step by step"): a scan older than
``stale_scan_periods`` LiDAR periods holds the last
desired heading at minimum steerage speed (a rudder ship with stopped propellers cannot
steer); older than ``stale_stop_periods`` the vessel is stopped. Mission complete: stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shipsim.common.geometry import wrap_angle as wrap

from . import control, governor, planners
from . import moving as mv
from .governor import Limit
from .params import AutonomyParams, GovernorParams
from .pid import HeadingPID
from .smooth import SmoothHeadingPID
from .planners.base import SAFE
from .waypoints import WaypointManager


@dataclass
class Decision:
    """What the pilot decided in one step."""

    command: dict[str, float]
    mode: str
    psi: float
    psi_goal: float
    psi_d: float
    active_waypoint: int
    distance: float
    zones: np.ndarray
    costs: np.ndarray
    limit: Limit | None = None
    """The governor's speed limit of this step (None: governor off, or no scan to judge by)."""


def make_controller(p: AutonomyParams) -> HeadingPID | SmoothHeadingPID:
    """The heading controller the parameters name (``paper`` or ``smooth``)."""
    if p.controller == "smooth":
        return SmoothHeadingPID(
            p.kp,
            p.ki,
            p.kd,
            p.output_limit,
            p.integral_limit,
            setpoint_rate=p.setpoint_rate,
            derivative_tau=p.derivative_tau,
            output_rate=p.output_rate,
        )
    return HeadingPID(p.kp, p.ki, p.kd, p.output_limit, p.integral_limit)


class Pilot:
    """Parameters: the vessel's :class:`AutonomyParams`, its mission, its LiDAR period, and
    its :class:`GovernorParams` (required when ``params.governor`` is on)."""

    def __init__(
        self,
        params: AutonomyParams,
        waypoints,
        goal,
        radius: float,
        lidar_period: float,
        governor_params: GovernorParams | None = None,
    ) -> None:
        self.p = params
        self.planner = planners.make(params.planner, params)
        self._plan_pose = getattr(self.planner, "plan_pose", None)
        if params.governor and governor_params is None:
            raise ValueError("the governor is on but has no parameters")
        self.gov = governor_params if params.governor else None
        self.pid = make_controller(params)
        self.wm = WaypointManager(waypoints, goal, radius)
        self.lidar_period = lidar_period
        self.last_t: float | None = None
        self.last_psi_d: float | None = None
        self.last_shaft: float | None = None
        self._empty = np.zeros(0, dtype=np.uint8)

    def _command(self, u: float, shaft: float) -> dict[str, float]:
        if self.p.actuation == "rudder":
            return control.rudder_command(u, self.p, shaft)
        return control.differential_command(u, self.p, shaft)

    def governed_shaft(self, limit: Limit, surge: float) -> float:
        """The shaft speed (rad/s; the Otter's base of both) that holds ``limit`` at surge
        speed ``surge`` (m/s): the steady shaft speed of the limit, blended toward full
        braking (astern for the Otter, the propeller stopped for an ahead-only ship) as the
        vessel runs up to ``brake_band`` above it."""
        g = self.gov
        if limit.reason == "clear":
            return self.p.cruise_shaft_speed
        steady = governor.shaft_for(limit.speed, g, self.p.cruise_shaft_speed)
        over = min(1.0, max(0.0, (surge - limit.speed) / g.brake_band))
        if over == 0.0:
            return steady
        brake = self.p.shaft_speed_min if self.p.actuation == "differential" else 0.0
        shaft = (1.0 - over) * steady + over * min(brake, 0.0)
        if g.steerage_shaft is not None and limit.reason != "no_safe_bearing":
            shaft = max(shaft, min(g.steerage_shaft, self.p.cruise_shaft_speed))
        return shaft

    def step(
        self,
        t: float,
        x: float,
        y: float,
        psi: float,
        ranges: np.ndarray | None,
        bearings: np.ndarray | None,
        scan_age: float,
        surge: float = 0.0,
        moving: list | None = None,
        length: float = 0.0,
    ) -> Decision:
        """Decide at time ``t`` (s) from the pose, the surge speed ``surge`` (m/s, for the
        governor) and the latest scan, ``scan_age`` s old; ``moving``: the other vessels as
        :class:`~.moving.Target` (from AIS), ``length`` the own hull's (m), for the governor's
        moving-ship rule (:mod:`.moving`)."""
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        target = self.wm.update(x, y)
        if target is None:
            return Decision(
                control.stopped(self.p), "complete", psi, psi, psi, self.wm.total, 0.0, self._empty, np.zeros(0)
            )
        psi_goal, dist = self.wm.bearing(x, y)
        limit = None
        stale = ranges is None or scan_age > self.p.stale_scan_periods * self.lidar_period
        if not stale:
            if self._plan_pose is not None:  # a planner with the richer hook (docs/howto/planner.md)
                plan = self._plan_pose(t, x, y, psi, target, ranges, bearings, psi_goal)
            else:
                plan = self.planner.plan(ranges, bearings, psi, psi_goal)
            psi_d, mode, zones, costs, shaft = plan.psi_d, plan.mode, plan.zones, plan.costs, self.p.cruise_shaft_speed
            asked = (
                getattr(plan, "speed_factor", 1.0) * self.p.cruise_shaft_speed
            )  # a planner that chooses its speed (colreg)
            self.last_psi_d = psi_d
            shaft = min(shaft, asked)
            if self.gov is not None:
                judged = ranges
                if moving:  # stop only for what stopping avoids
                    judged, _ = mv.governor_scan(
                        ranges, bearings, x, y, psi, length, self.p.cruise_speed, moving, surge
                    )
                limit = governor.speed_limit(judged, bearings, float(wrap(psi_d - psi)), self.gov)
                shaft = min(self.governed_shaft(limit, surge), asked)
                if self.last_shaft is not None and dt > 0:  # speeding up is ramped; braking is at once
                    shaft = min(shaft, self.last_shaft + self.gov.shaft_rise_rate * dt)
                self.last_shaft = shaft
        elif self.last_psi_d is not None and scan_age <= self.p.stale_stop_periods * self.lidar_period:
            psi_d, mode, shaft = self.last_psi_d, "hold", self.p.steerage_shaft_speed
            zones, costs = self._empty, np.zeros(0)
        else:
            self.pid.reset()
            return Decision(
                control.stopped(self.p), "stop", psi, psi_goal, psi, self.wm.index, dist, self._empty, np.zeros(0)
            )
        u = self.pid.heading(psi_d, psi, dt)
        return Decision(
            self._command(u, shaft),
            mode,
            psi,
            float(wrap(psi_goal)),
            float(wrap(psi_d)),
            self.wm.index,
            dist,
            zones,
            costs,
            limit,
        )


def safe_fraction(decision: Decision) -> float:
    """Share of bearings that were safe (for logs and tests)."""
    return float(np.mean(decision.zones == SAFE)) if len(decision.zones) else math.nan
