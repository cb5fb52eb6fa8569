"""Mission progress: which target of a mission is active, advanced within the acceptance radius.

May touch: math, numpy. Pure.

One rule for the whole system: the targets are the mission's waypoints in order, then its
goal; a target is reached when the vessel's position comes within the acceptance radius,
and several at once when they lie close together. The autonomy steers by it and the world
judges by it, so "mission complete" means the same to both.
"""

from __future__ import annotations

import math

import numpy as np


class MissionProgress:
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

    @classmethod
    def of(cls, mission) -> MissionProgress:
        """The progress of a :class:`~shipsim.common.messages.Mission`."""
        return cls(mission.waypoints, (mission.goal.x, mission.goal.y), mission.acceptance_radius)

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
