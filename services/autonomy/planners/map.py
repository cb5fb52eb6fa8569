"""The ``map`` planner: an occupancy map of everything the vessel has seen, a hybrid A* path
over it to the active waypoint, followed with the paper's local cost function (not in the
paper: a planner beside it).

May touch: numpy, the occupancy grid, cost field, hybrid A* and paper planner modules here,
the map parameters (:func:`~shipsim.services.autonomy.params.load_map`). Pure: it is given
the vessel's own pose, its scan and its active target, nothing of the world.

Per control step (:meth:`MapPlanner.plan_pose`, the pilot's richer hook, docs/howto/planner.md):

1. **Map** (:mod:`.occupancy`): the scan's returns go into a grid that grows as the vessel
   goes; unknown space is free (optimistic), so the path runs straight at what is not seen yet
   and bends when it is.
2. **Plan**, when due (every ``replan_period`` s, at once when the path ahead meets a newly
   seen obstacle, the target changes or the vessel is ``max_deviation`` m off the path): the
   cost-to-go from the target (:mod:`.costfield`, Dijkstra over the inflated grid), then a
   hybrid A* path from the pose that keeps the turning radius (:mod:`.hybrid_astar`, Dolgov et
   al. 2008).
3. **Follow**: the point ``lookahead`` m along the path from its nearest point is the local
   goal; the paper's cost function (:class:`~.paper.PaperPlanner`, eqs. 12-16, with the map's
   ``local_r_avoid`` and ``local_margin``) picks the heading toward it among the bearings safe
   in this scan, for what is close and not yet in the map; the pilot's PID and governor do the
   rest.

With no path at all (the vessel boxed in on the map), it steers as the paper planner would,
for the target itself.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .base import Plan
from .costfield import cost_to_go
from .hybrid_astar import plan_path
from .occupancy import OccupancyGrid
from .paper import PaperPlanner


class MapPlanner:
    """Parameters (``params``): the vessel's AutonomyParams (for ``half_beam`` and its kind,
    whose ``data/map_<kind>.toml`` is loaded), or ``map_params`` given directly."""

    name = "map"

    def __init__(self, params, map_params=None) -> None:
        from shipsim.services.autonomy.params import load_map

        self.m = map_params if map_params is not None else load_map(getattr(params, "kind", ""))
        m = self.m
        self.local = PaperPlanner(
            SimpleNamespace(r_avoid=m.local_r_avoid, half_beam=float(params.half_beam), margin=m.local_margin)
        )
        self.grid = OccupancyGrid(m.cell, m.r_soft, m.grow)
        self.path: np.ndarray | None = None
        self.reached = False
        self.s: np.ndarray | None = None  # arc length along the path, m
        self.nearest = 0
        self.t_plan = -math.inf
        self.target: tuple[float, float] | None = None
        self.checked_version = -1
        self.plans = 0
        self.expansions = 0

    # -- the plain interface: no pose, no target; the map planner needs both
    def plan(self, ranges: np.ndarray, bearings: np.ndarray, psi: float, psi_goal: float) -> Plan:
        """Without a pose the map planner cannot map: the paper's local choice toward the goal."""
        return self.local.plan(ranges, bearings, psi, psi_goal)

    # -- the richer hook the pilot calls when a planner defines it
    def plan_pose(
        self,
        t: float,
        x: float,
        y: float,
        psi: float,
        target: tuple[float, float],
        ranges: np.ndarray,
        bearings: np.ndarray,
        psi_goal: float,
    ) -> Plan:
        """One decision at time ``t`` (s) from the pose (x, y m; psi rad), the active target
        (x, y m), the scan (ranges m per body-frame bearing rad) and the target's bearing
        ``psi_goal`` (rad)."""
        g = self.grid
        tx, ty = float(target[0]), float(target[1])
        g.ensure(min(x, tx), max(x, tx), min(y, ty), max(y, ty))
        g.add_scan(x, y, psi, ranges, bearings)
        if self._due(t, x, y, (tx, ty)):
            self._replan(t, x, y, psi, (tx, ty))
        if self.path is None or len(self.path) < 2:
            return self.local.plan(ranges, bearings, psi, psi_goal)
        cx, cy = self._carrot(x, y, (tx, ty))
        return self.local.plan(ranges, bearings, psi, math.atan2(cy - y, cx - x))

    def _due(self, t: float, x: float, y: float, target: tuple[float, float]) -> bool:
        m = self.m
        if self.path is None or target != self.target or t - self.t_plan >= m.replan_period:
            return True
        self._advance(x, y)
        p = self.path[self.nearest]
        if math.hypot(p[0] - x, p[1] - y) > m.max_deviation:
            return True
        if self.grid.version != self.checked_version:  # a new obstacle may lie on the path ahead
            self.checked_version = self.grid.version
            s0 = self.s[self.nearest]
            k = self.nearest
            while k < len(self.path) and self.s[k] - s0 <= m.check_ahead:
                if self.grid.clearance(self.path[k, 0], self.path[k, 1]) < m.r_min:
                    return True
                k += 1
        return False

    def _replan(self, t: float, x: float, y: float, psi: float, target: tuple[float, float]) -> None:
        m = self.m
        self.t_plan, self.target = t, target
        self.checked_version = self.grid.version
        field = cost_to_go(self.grid, target, (x, y), m)
        path, reached, expansions = plan_path(self.grid, field, (x, y, psi), target, m)
        self.plans += 1
        self.expansions = expansions
        if len(path) < 2:
            self.path = None
            return
        self.path, self.reached, self.nearest = path, reached, 0
        self.s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1])))))

    def _advance(self, x: float, y: float) -> None:
        """Move ``nearest`` to the path point nearest the vessel, searching a little ahead."""
        k0 = self.nearest
        k1 = min(len(self.path), k0 + 12)
        d = np.hypot(self.path[k0:k1, 0] - x, self.path[k0:k1, 1] - y)
        self.nearest = k0 + int(np.argmin(d))

    def _carrot(self, x: float, y: float, target: tuple[float, float]) -> tuple[float, float]:
        """The point ``lookahead`` m along the path beyond its point nearest the vessel (the
        target itself once the path's end is nearer and reaches it)."""
        self._advance(x, y)
        want = self.s[self.nearest] + self.m.lookahead
        if want >= self.s[-1]:
            return target if self.reached else (float(self.path[-1, 0]), float(self.path[-1, 1]))
        k = int(np.searchsorted(self.s, want))
        a, b = self.path[k - 1], self.path[k]
        f = (want - self.s[k - 1]) / max(self.s[k] - self.s[k - 1], 1e-9)
        return float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1]))
