"""The planner interface.

May touch: numpy. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

SAFE, OBSTACLE, DANGER = 0, 1, 2


@dataclass
class Plan:
    """One planning decision.

    Attributes
    ----------
    psi_d : float
        Desired heading, rad (world frame, wrapped to (-pi, pi]).
    mode : str
        ``goal`` (heading straight for the goal) or ``avoid`` (cost-function choice).
    zones : ndarray of uint8
        Per bearing: SAFE, OBSTACLE or DANGER (extra danger zone ez+/ez-).
    costs : ndarray of float
        Total cost per bearing (+inf where not safe).
    speed_factor : float
        The shaft speed asked for, as a fraction of the cruise shaft speed (1: cruise; the
        governor may lower it further). Only planners that choose a speed set it (``colreg``).
    """

    psi_d: float
    mode: str
    zones: np.ndarray
    costs: np.ndarray
    speed_factor: float = 1.0


class Planner(Protocol):
    name: str

    def plan(self, ranges: np.ndarray, bearings: np.ndarray, psi: float, psi_goal: float) -> Plan: ...
