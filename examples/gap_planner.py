"""A planner of your own for shipsim's autonomy: steer for the free bearing nearest the goal.

Not a program: a module the autonomy imports by its path. From the repository root::

    PYTHONPATH=examples shipsim run scenario1 --planner gap_planner:GapPlanner --compose all

The interface (docs/howto/planner.md): a class with a ``name`` (an id), ``__init__(params)`` (the
vessel's autonomy parameters: ``r_avoid`` in m, ``half_beam``, ``margin``, ...) and
``plan(ranges, bearings, psi, psi_goal)`` returning an object with ``psi_d`` (desired heading,
rad, world frame), ``mode`` (``"goal"`` or ``"avoid"``), ``zones`` (uint8 per bearing: 0 safe,
1 obstacle, 2 extra danger) and ``costs`` (float per bearing, +inf where not safe). Nothing
from shipsim is needed; the safety governor and the heading controller work with it as with
the paper's planner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class GapPlan:
    psi_d: float
    mode: str
    zones: np.ndarray
    costs: np.ndarray


def _wrap(a):
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


class GapPlanner:
    """A bearing is free when the rays within the hull's half width plus margin of it (at
    r_avoid) all reach beyond r_avoid; of the free bearings the one nearest the goal is taken,
    with no free bearing the longest ray."""

    name = "gap"

    def __init__(self, params) -> None:
        self.r_avoid = float(params.r_avoid)
        self.width = float(params.half_beam + params.margin)

    def plan(self, ranges, bearings, psi, psi_goal):
        r = np.where(np.isnan(ranges), -np.inf, np.asarray(ranges, dtype=float))
        b = np.asarray(bearings, dtype=float)
        blocked = r <= self.r_avoid
        step = abs(float(b[1] - b[0])) if len(b) > 1 else math.pi
        # a bearing within the hull's half width plus margin of a blocked ray, at that ray's
        # range, is not free either (the hull would pass too close)
        span = np.arctan2(self.width, np.maximum(np.where(np.isfinite(r), r, 0.0), 0.5))[blocked]
        gap = np.abs(_wrap(b[:, None] - b[blocked][None, :]))
        near = (gap <= span[None, :] + 0.5 * step).any(axis=1) if blocked.any() else np.zeros(len(b), dtype=bool)
        zones = np.where(blocked, 1, np.where(near, 2, 0)).astype(np.uint8)
        offset = np.abs(_wrap(psi + b - psi_goal))
        costs = np.where(zones == 0, offset, np.inf)
        if np.isfinite(costs).any():
            k = int(np.argmin(costs))
            mode = "goal" if offset[k] <= step else "avoid"
        else:
            k, mode = int(np.argmax(r)), "avoid"
        return GapPlan(float(_wrap(psi + b[k])), mode, zones, costs)
