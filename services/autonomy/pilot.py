"""One vessel's autonomy, transport-free: waypoints -> planner -> heading PID -> actuators.

May touch: the planner, PID, waypoint and control modules. Pure: the service feeds it the
vessel's state and scan and publishes what it returns.

Safety (README "Autonomy", item 4): a scan older than ``stale_scan_periods`` LiDAR periods holds the last
desired heading at minimum steerage speed (a rudder ship with stopped propellers cannot
steer); older than ``stale_stop_periods`` the vessel is stopped. Mission complete: stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shipsim.common.geometry import wrap_angle as wrap

from . import control, planners
from .params import AutonomyParams
from .pid import HeadingPID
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


class Pilot:
    """Parameters: the vessel's :class:`AutonomyParams`, its mission, its LiDAR period."""

    def __init__(self, params: AutonomyParams, waypoints, goal, radius: float, lidar_period: float) -> None:
        self.p = params
        self.planner = planners.make(params.planner, params)
        self.pid = HeadingPID(params.kp, params.ki, params.kd, params.output_limit, params.integral_limit)
        self.wm = WaypointManager(waypoints, goal, radius)
        self.lidar_period = lidar_period
        self.last_t: float | None = None
        self.last_psi_d: float | None = None
        self._empty = np.zeros(0, dtype=np.uint8)

    def _command(self, u: float, shaft: float) -> dict[str, float]:
        if self.p.actuation == "rudder":
            return control.rudder_command(u, self.p, shaft)
        return control.differential_command(u, self.p, shaft)

    def step(self, t: float, x: float, y: float, psi: float, ranges: np.ndarray | None,
             bearings: np.ndarray | None, scan_age: float) -> Decision:
        """Decide at time ``t`` (s) from the pose and the latest scan, ``scan_age`` s old."""
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        target = self.wm.update(x, y)
        if target is None:
            return Decision(control.stopped(self.p), "complete", psi, psi, psi, self.wm.total, 0.0,
                            self._empty, np.zeros(0))
        psi_goal, dist = self.wm.bearing(x, y)
        stale = ranges is None or scan_age > self.p.stale_scan_periods * self.lidar_period
        if not stale:
            plan = self.planner.plan(ranges, bearings, psi, psi_goal)
            psi_d, mode, zones, costs, shaft = plan.psi_d, plan.mode, plan.zones, plan.costs, self.p.cruise_shaft_speed
            self.last_psi_d = psi_d
        elif self.last_psi_d is not None and scan_age <= self.p.stale_stop_periods * self.lidar_period:
            psi_d, mode, shaft = self.last_psi_d, "hold", self.p.steerage_shaft_speed
            zones, costs = self._empty, np.zeros(0)
        else:
            self.pid.reset()
            return Decision(control.stopped(self.p), "stop", psi, psi_goal, psi, self.wm.index, dist,
                            self._empty, np.zeros(0))
        u = self.pid.update(psi_d - psi, dt)
        return Decision(self._command(u, shaft), mode, psi, float(wrap(psi_goal)), float(wrap(psi_d)),
                        self.wm.index, dist, zones, costs)


def safe_fraction(decision: Decision) -> float:
    """Share of bearings that were safe (for logs and tests)."""
    return float(np.mean(decision.zones == SAFE)) if len(decision.zones) else math.nan
