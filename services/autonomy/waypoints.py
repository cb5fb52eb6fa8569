"""The waypoint manager: the active waypoint, advanced within the acceptance radius.

May touch: math, numpy. Pure.
"""

from __future__ import annotations

import math

import numpy as np


class WaypointManager:
    """Waypoints in order, then the goal.

    Parameters
    ----------
    waypoints : array (N, 2)
        Intermediate waypoints (north, east), m.
    goal : (float, float)
        Final goal, m.
    radius : float
        Acceptance radius, m.
    """

    def __init__(self, waypoints, goal, radius: float) -> None:
        self.targets = [tuple(map(float, w)) for w in np.asarray(waypoints, dtype=float).reshape(-1, 2)]
        self.targets.append((float(goal[0]), float(goal[1])))
        self.radius = float(radius)
        self.index = 0

    @property
    def complete(self) -> bool:
        return self.index >= len(self.targets)

    @property
    def total(self) -> int:
        return len(self.targets)

    def update(self, x: float, y: float) -> tuple[float, float] | None:
        """Advance past every target within the radius of (x, y); the active target, or
        None when the mission is complete."""
        while not self.complete and math.dist((x, y), self.targets[self.index]) < self.radius:
            self.index += 1
        return None if self.complete else self.targets[self.index]

    def bearing(self, x: float, y: float) -> tuple[float, float]:
        """(psi_goal, distance): bearing from north, clockwise (rad) and range (m) to the
        active target."""
        tx, ty = self.targets[min(self.index, len(self.targets) - 1)]
        return math.atan2(ty - y, tx - x), math.dist((x, y), (tx, ty))
