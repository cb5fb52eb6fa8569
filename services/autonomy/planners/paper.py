"""The paper's LiDAR cost-function avoidance ("paper" planner), section 3.4, eqs. (12)-(16).

May touch: numpy. Pure: one scan in, one decision out.

1. Zones (eqs. 12-13): a ray with r_i > r_avoid is safe, r_i < r_avoid is obstacle. A ray
   with no return (+inf) is safe; one nearer than the sensor's minimum (-inf) is obstacle.
2. Extra danger zones ez+ and ez- (Fig. 6): around every obstacle bearing theta_i the rays
   within atan((B/2 + margin) / r_i) on either side are removed from the safe set, so the
   ship's side clears what it turns past.
3. Cost over the safe bearings (eqs. 14-16): C_T = C_r(r_i) + C_psi(e_psi), with
   e_psi = |wrap(psi + theta_i - psi_goal)| in degrees, C_psi = e_psi for e_psi <= 10 deg
   and 10 e_psi above, and C_r = r_avoid - r_i if r_i < r_avoid, else r_avoid. On a safe ray
   r_i > r_avoid, so eq. (15) makes C_r the constant r_avoid: among safe bearings the choice
   is by heading error alone. The equations are implemented as written (metres and degrees
   added without weights, as in the paper).
4. Goal priority (eq. 16): if the bearing of the goal lies in the safe set, psi_d = psi_goal;
   otherwise psi_d = psi + theta of the least-cost safe bearing. With no safe bearing at all,
   the bearing with the longest range is taken (the paper does not say; documented choice).
"""

from __future__ import annotations

import math

import numpy as np

from .base import DANGER, OBSTACLE, SAFE, Plan


def wrap(a):
    """Angles to (-pi, pi], rad (works on arrays)."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


def _covered(centres: np.ndarray, spans: np.ndarray, n: int, wrap_around: bool) -> np.ndarray:
    """Which of ``n`` bearings lie within ``spans[j]`` bearings of ``centres[j]`` for some j
    (the union of the intervals [c - w, c + w]; modulo n on a full turn, else clipped), by
    counting interval starts and ends: no loop over the obstacle rays."""
    if wrap_around:  # on [0, 3n) every interval is whole; folding the thirds wraps it
        spans = np.minimum(spans, n)
        lo, hi, size = centres - spans + n, centres + spans + n, 3 * n
    else:
        lo, hi, size = np.maximum(centres - spans, 0), np.minimum(centres + spans, n - 1), n
    depth = np.cumsum(np.bincount(lo, minlength=size + 1) - np.bincount(hi + 1, minlength=size + 1))[:size]
    return (depth.reshape(3, n).sum(axis=0) if wrap_around else depth) > 0


class PaperPlanner:
    """Parameters (``params``): ``r_avoid`` (m), ``half_beam`` (m), ``margin`` (m)."""

    name = "paper"

    def __init__(self, params) -> None:
        self.r_avoid = float(params.r_avoid)
        self.half_beam = float(params.half_beam)
        self.margin = float(params.margin)

    def zones(self, ranges: np.ndarray, bearings: np.ndarray) -> np.ndarray:
        """Eqs. (12)-(13) and the extra danger zones of Fig. 6."""
        r = np.asarray(ranges, dtype=float)
        zones = np.where(r > self.r_avoid, SAFE, OBSTACLE).astype(np.uint8)
        obstacle = np.nonzero(zones == OBSTACLE)[0]
        if len(obstacle) and len(bearings) > 1:
            step = abs(float(bearings[1] - bearings[0]))
            full_turn = abs(step * len(bearings) - 2 * math.pi) < 1e-6
            rr = np.where(np.isfinite(r[obstacle]), np.maximum(r[obstacle], 1e-3), 1e-3)
            widths = np.arctan2(self.half_beam + self.margin, rr)
            n = len(bearings)
            if step > 0:  # (a span beyond every bearing is every bearing: a scan with a zero or
                with np.errstate(over="ignore"):  # subnormal increment, sent by a stray client)
                    spans = np.ceil(np.minimum(widths / step, n) - 1e-9).astype(int)
            else:
                spans = np.full(len(widths), n)
            zones[_covered(obstacle, spans, len(bearings), full_turn) & (zones == SAFE)] = DANGER
        return zones

    def costs(self, ranges: np.ndarray, bearings: np.ndarray, zones: np.ndarray, psi: float,
              psi_goal: float) -> np.ndarray:
        """Eqs. (14)-(16): C_T per bearing, +inf where the bearing is not safe."""
        r = np.asarray(ranges, dtype=float)
        e_psi = np.degrees(np.abs(wrap(psi + bearings - psi_goal)))
        c_psi = np.where(e_psi <= 10.0, e_psi, 10.0 * e_psi)
        c_r = np.where(r < self.r_avoid, self.r_avoid - r, self.r_avoid)
        return np.where(zones == SAFE, c_r + c_psi, np.inf)

    def plan(self, ranges: np.ndarray, bearings: np.ndarray, psi: float, psi_goal: float) -> Plan:
        bearings = np.asarray(bearings, dtype=float)
        zones = self.zones(ranges, bearings)
        costs = self.costs(ranges, bearings, zones, psi, psi_goal)
        goal_rel = float(wrap(psi_goal - psi))
        offsets = np.abs(wrap(bearings - goal_rel))
        nearest = int(np.argmin(offsets))
        step = abs(float(bearings[1] - bearings[0])) if len(bearings) > 1 else math.pi
        if zones[nearest] == SAFE and offsets[nearest] <= step / 2 + 1e-9:  # the goal is seen, and clear
            return Plan(float(wrap(psi_goal)), "goal", zones, costs)
        if np.isfinite(costs).any():
            k = int(np.argmin(costs))
        else:
            r = np.where(np.isnan(ranges), -np.inf, ranges)
            k = int(np.argmax(r))
        return Plan(float(wrap(psi + bearings[k])), "avoid", zones, costs)
