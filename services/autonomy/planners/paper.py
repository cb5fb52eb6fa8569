"""The paper's LiDAR cost-function avoidance ("paper" planner), section 3.4, eqs. (12)-(16).

May touch: numpy, numba (through :mod:`shipsim.common.jit`). Pure: one scan in, one decision
out.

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

from shipsim.common.jit import njit

from .base import DANGER, OBSTACLE, SAFE, Plan


def wrap(a):
    """Angles to (-pi, pi], rad (works on arrays)."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


@njit
def _wrap1(a):
    """:func:`wrap` of one angle, compiled: pi - mod(pi - a, 2 pi), with the remainder of
    the divisor's sign as numpy's ``mod`` takes it, so both give the same bits."""
    return math.pi - (math.pi - a) % (2 * math.pi)


@njit
def _classify(ranges, r_avoid, zones):
    """Eqs. (12)-(13) into ``zones``; the obstacle bearings' indices and their ranges for
    the danger widths (an unknown or too-near range counts as 1 mm)."""
    n = ranges.shape[0]
    obstacle = np.empty(n, dtype=np.int64)
    near = np.empty(n)
    m = 0
    for i in range(n):
        r = ranges[i]
        if r > r_avoid:
            zones[i] = SAFE
        else:
            zones[i] = OBSTACLE
            obstacle[m] = i
            near[m] = max(r, 1e-3) if math.isfinite(r) else 1e-3
            m += 1
    return obstacle[:m], near[:m]


@njit
def _mark_danger(zones, obstacle, widths, step, full_turn):
    """Fig. 6: every safe bearing within ``widths[j]`` (rad) of obstacle bearing
    ``obstacle[j]`` becomes DANGER. The half-width in bearings is ceil(width / step); the
    union of the intervals [c - w, c + w] (modulo the bearing count on a full turn, else
    clipped) is marked by counting interval starts and ends."""
    n = zones.shape[0]
    size = 3 * n if full_turn else n  # on [0, 3n) a wrapped interval is whole; fold the thirds
    ends = np.zeros(size + 1, dtype=np.int64)
    for j in range(obstacle.shape[0]):
        # (a span beyond every bearing is every bearing: a zero or subnormal increment)
        w = n if step <= 0.0 else int(math.ceil(min(widths[j] / step, n) - 1e-9))
        c = obstacle[j]
        if full_turn:
            w = min(w, n)
            lo, hi = c - w + n, c + w + n
        else:
            lo, hi = max(c - w, 0), min(c + w, n - 1)
        ends[lo] += 1
        ends[hi + 1] -= 1
    depth = 0
    for i in range(size):
        depth += ends[i]
        if depth > 0 and zones[i % n] == SAFE:
            zones[i % n] = DANGER


@njit
def _choose(ranges, bearings, zones, psi, psi_goal, r_avoid, costs):
    """Eqs. (14)-(16) into ``costs`` (+inf where not safe), then the choice: (0, index of
    the goal bearing) when the goal is seen and safe, else (1, the least-cost safe bearing),
    or with none safe (1, the longest range)."""
    n = ranges.shape[0]
    deg = 180.0 / np.pi
    any_safe = False
    for i in range(n):
        if zones[i] != SAFE:
            costs[i] = np.inf
            continue
        e_psi = abs(_wrap1(psi + bearings[i] - psi_goal)) * deg
        c_psi = e_psi if e_psi <= 10.0 else 10.0 * e_psi
        c_r = r_avoid - ranges[i] if ranges[i] < r_avoid else r_avoid
        costs[i] = c_r + c_psi
        any_safe = any_safe or math.isfinite(costs[i])
    goal_rel = _wrap1(psi_goal - psi)
    nearest, offset = 0, np.inf
    for i in range(n):
        o = abs(_wrap1(bearings[i] - goal_rel))
        if o < offset:
            nearest, offset = i, o
    step = abs(bearings[1] - bearings[0]) if n > 1 else np.pi
    if zones[nearest] == SAFE and offset <= step / 2 + 1e-9:
        return 0, nearest
    k = 0
    if any_safe:
        for i in range(1, n):
            if costs[i] < costs[k]:
                k = i
    else:
        best = -np.inf
        for i in range(n):
            r = -np.inf if math.isnan(ranges[i]) else ranges[i]
            if r > best or i == 0:
                k, best = i, r
    return 1, k


class PaperPlanner:
    """Parameters (``params``): ``r_avoid`` (m), ``half_beam`` (m), ``margin`` (m)."""

    name = "paper"

    def __init__(self, params) -> None:
        self.r_avoid = float(params.r_avoid)
        self.half_beam = float(params.half_beam)
        self.margin = float(params.margin)

    def zones(self, ranges: np.ndarray, bearings: np.ndarray) -> np.ndarray:
        """Eqs. (12)-(13) and the extra danger zones of Fig. 6."""
        r = np.ascontiguousarray(ranges, dtype=float)
        zones = np.empty(len(r), dtype=np.uint8)
        obstacle, near = _classify(r, self.r_avoid, zones)
        if len(obstacle) and len(bearings) > 1:
            step = abs(float(bearings[1] - bearings[0]))
            full_turn = abs(step * len(bearings) - 2 * math.pi) < 1e-6
            widths = np.arctan2(self.half_beam + self.margin, near)  # (numpy's arctan2, as always)
            _mark_danger(zones, obstacle, widths, step, full_turn)
        return zones

    def costs(
        self, ranges: np.ndarray, bearings: np.ndarray, zones: np.ndarray, psi: float, psi_goal: float
    ) -> np.ndarray:
        """Eqs. (14)-(16): C_T per bearing, +inf where the bearing is not safe."""
        r = np.ascontiguousarray(ranges, dtype=float)
        b = np.ascontiguousarray(bearings, dtype=float)
        if not r.shape == b.shape == np.shape(zones):
            raise ValueError(f"ranges, bearings and zones differ in shape: {r.shape}, {b.shape}, {np.shape(zones)}")
        out = np.empty(len(r))
        if len(r):
            _choose(r, b, np.ascontiguousarray(zones, dtype=np.uint8), float(psi), float(psi_goal), self.r_avoid, out)
        return out

    def plan(self, ranges: np.ndarray, bearings: np.ndarray, psi: float, psi_goal: float) -> Plan:
        ranges = np.ascontiguousarray(ranges, dtype=float)
        bearings = np.ascontiguousarray(bearings, dtype=float)
        if not len(ranges) or ranges.shape != bearings.shape:
            raise ValueError(
                f"a scan needs one bearing per range, at least one: got {ranges.shape} and {bearings.shape}"
            )
        zones = self.zones(ranges, bearings)
        costs = np.empty(len(zones))
        mode, k = _choose(ranges, bearings, zones, float(psi), float(psi_goal), self.r_avoid, costs)
        if mode == 0:  # the goal is seen, and clear
            return Plan(float(wrap(psi_goal)), "goal", zones, costs)
        return Plan(float(wrap(psi + bearings[k])), "avoid", zones, costs)
