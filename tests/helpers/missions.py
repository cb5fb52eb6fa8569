"""A stand-in for the world in tests that host a component without one: it serves one
vessel's mission (what the autonomy asks for when it starts).

May touch: the component host it is added to.
"""

from __future__ import annotations

import numpy as np

from shipsim.common import keys
from shipsim.common.component import Component
from shipsim.common.messages import Mission, Point2


class MissionServer(Component):
    """Serves ``vessel``'s mission: no waypoints, a goal at (``goal_x``, 0) m, acceptance
    radius 1 m. Named ``world``, as the service that serves missions."""

    name = "world"

    def __init__(self, vessel: str = "own", goal_x: float = 9.0) -> None:
        self.vessel = vessel
        self.goal_x = goal_x

    def start(self, io) -> None:
        mission = Mission(
            stamp=0.0,
            vessel_id=self.vessel,
            waypoints=np.zeros((0, 2)),
            goal=Point2(x=self.goal_x, y=0.0),
            acceptance_radius=1.0,
        )
        io.serve(keys.mission(io.run, self.vessel), mission)
