"""The waypoint manager: the mission's progress rule (:mod:`shipsim.common.mission`) and the
bearing to the active target.

May touch: math, the mission progress rule. Pure.
"""

from __future__ import annotations

import math

from shipsim.common.mission import MissionProgress


class WaypointManager(MissionProgress):
    """Waypoints in order, then the goal (parameters of :class:`MissionProgress`)."""

    def bearing(self, x: float, y: float) -> tuple[float, float]:
        """(psi_goal, distance): bearing from north, clockwise (rad) and range (m) to the
        active target."""
        tx, ty = self.targets[min(self.index, len(self.targets) - 1)]
        return math.atan2(ty - y, tx - x), math.dist((x, y), (tx, ty))
