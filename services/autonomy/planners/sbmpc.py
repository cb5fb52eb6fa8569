"""Scenario-based MPC of collision avoidance: the cost of each candidate course offset over a
prediction horizon (Johansen, Perez and Cristofaro 2016, "Ship collision avoidance and
COLREGS compliance using simulation-based control behavior selection with predictive hazard
assessment", IEEE T-ITS 17(12), section III; not the paper's planner).

May touch: numpy, the two-segment candidates (:mod:`.branching`). Pure: the own pose, the
candidates and the targets' straight-line predictions in, one cost per candidate out.

Frames: x north, y east (m), headings from north, clockwise (rad); offsets to starboard
positive. For each candidate (course offset chi_k, speed factor P_k) the own ship is predicted turning at ``turn_rate``
from its heading psi toward the course psi_goal + chi_k and holding it at the speed P_k V,
sampled every ``prediction_step`` s up to the horizon T; each target i runs straight at its
reported velocity (Johansen section III-B). The cost of candidate k (Johansen eq. 5) is

    H_k = max_i ( max_t C_i,k(t) R_i,k(t) + kappa_i mu_i,k ) + f(chi_k) + g(chi_k, chi_last)

- collision risk (eq. 6): R = (T / t)^p (d_safe / d(t))^q where the predicted distance
  d(t) <= d_safe, else 0;
- collision cost (eq. 7): C = K_coll max(|v_own - v_i| / V, floor)^2 (velocities in units of
  V; the floor, ours, keeps a slow overtaking target costly);
- COLREG cost kappa mu (eq. 8, with the violations shipsim scores, ``common/colreg_score.py``):
  a port offset against a target with ``port`` set (head-on, give-way, stand-on crossing:
  rules 14, 15, 17(c)) costs ``kappa_port``; crossing the track of a target with ``ahead``
  set ahead of it (rule 15) ``kappa_ahead``; any offset against a target with ``hold`` set
  (a course or speed change of the stand-on vessel before it may act, rule 17 a(i))
  ``kappa_stand_on``, and its risk
  is not counted until then (ours: Johansen's stand-on term is a cost only; with
  ``stand_on_risk_when_moved`` it is waived only for the candidate that keeps course and
  speed: a manoeuvre made for another target owns its risk to the held one);
- deviation f (eq. 9): k_P (1 - P) + k_chi (chi / 90 deg)^2, with k_chi to port above
  k_chi to starboard; P is the candidate's speed factor (its speed P V, its turn rate P times
  the cruise one, conservative for a rudder ship);
- hysteresis g (eq. 9): k_dP |P - P_last| + k_dchi |chi - chi_last| / 90 deg, to port or
  starboard of the last.

A candidate may have a return time t_r (:mod:`.branching`, ours): (chi_k, P_k) until t_r, then
offset 0 at P = 1; its f is weighted by the share of the prediction it holds (chi_k, P_k), and
its g counts the return's change too (else re-choosing it every decision would hold the offset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import branching

RIGHT_ANGLE = math.pi / 2


@dataclass(frozen=True)
class Targets:
    """The targets as predicted: position (m) now, velocity (m/s, world frame), the COLREG
    terms that apply to each (bool arrays, one per target) and its safety distance."""

    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    port: np.ndarray
    ahead: np.ndarray
    hold: np.ndarray
    d_safe: np.ndarray
    """Safety distance of each target, m."""


def own_paths(x, y, psi, course, speed, turn_rate, times, t_return=None, course2=None, speed2=None, rate2=None):
    """The own ship's predicted positions and velocities for each candidate course (with
    ``t_return``, s (K): that course until then, then ``course2`` (rad) at ``speed2`` (m/s),
    turning at ``rate2`` (rad/s); :mod:`.branching`).

    Parameters
    ----------
    x, y, psi : float
        Pose now (m, m, rad).
    course : ndarray
        Candidate courses, rad (K).
    speed : ndarray
        Speed of each candidate, m/s (K).
    turn_rate : ndarray
        Rate of turn toward each course, rad/s (K).
    times : ndarray
        Prediction times after now, s (N, increasing, the first > 0).

    Returns
    -------
    px, py, vx, vy : ndarray
        Positions (m) and velocities (m/s), (K, N).
    """
    course = np.asarray(course, dtype=float)
    k = course.shape
    speed = np.broadcast_to(np.asarray(speed, dtype=float), k)
    t_r = np.full(k, math.inf) if t_return is None else np.broadcast_to(np.asarray(t_return, dtype=float), k)
    heading = branching.headings(
        psi,
        course,
        turn_rate,
        t_r,
        course2 if course2 is not None else course,
        rate2 if rate2 is not None else turn_rate,
        times,
    )
    sp = branching.speeds(speed, t_r, speed2 if speed2 is not None else speed, times)
    vx, vy = sp * np.cos(heading), sp * np.sin(heading)
    dt = np.diff(np.concatenate(([0.0], times)))
    # the trapezoid on the velocity between samples
    vx0 = np.concatenate((speed[:, None] * math.cos(psi), vx[:, :-1]), axis=1)
    vy0 = np.concatenate((speed[:, None] * math.sin(psi), vy[:, :-1]), axis=1)
    px = x + np.cumsum(0.5 * (vx + vx0) * dt, axis=1)
    py = y + np.cumsum(0.5 * (vy + vy0) * dt, axis=1)
    return px, py, vx, vy


def crosses_ahead(ox, oy, tx, ty, tvx, tvy) -> np.ndarray:
    """Whether the own ship's predicted path crosses each target's track ahead of it before
    their closest approach: in the target's frame the own ship's lateral offset changes sign
    while it is forward of the target. Shapes: own (K, N), target (M, N) or (M, 1) for its
    velocity; out (K, M)."""
    speed = np.hypot(tvx, tvy)
    ux = np.where(speed > 1e-9, tvx / np.maximum(speed, 1e-9), 0.0)[None]  # (1, M, 1)
    uy = np.where(speed > 1e-9, tvy / np.maximum(speed, 1e-9), 0.0)[None]
    dx = ox[:, None, :] - tx[None]  # (K, M, N)
    dy = oy[:, None, :] - ty[None]
    ahead = dx * ux + dy * uy
    lateral = -dx * uy + dy * ux
    d = np.hypot(dx, dy)
    before = np.arange(d.shape[2])[None, None, :] <= np.argmin(d, axis=2)[:, :, None]
    flip = (np.sign(lateral[:, :, 1:]) != np.sign(lateral[:, :, :-1])) & (ahead[:, :, 1:] > 0) & before[:, :, 1:]
    return flip.any(axis=2) & (speed[None, :, 0] > 1e-9)


def evaluate(
    x: float,
    y: float,
    psi: float,
    psi_goal: float,
    offsets: np.ndarray,
    factors: np.ndarray,
    speed: float,
    length: float,
    targets: Targets,
    chi_last: float,
    factor_last: float,
    p,
    reach: float = math.inf,
    t_return: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Johansen's cost H_k of every candidate offset (eq. 5) and the least predicted distance
    to each target per candidate.

    Parameters
    ----------
    x, y, psi : float
        Own pose now (m, m, rad).
    psi_goal : float
        Bearing to the active waypoint, rad: the offsets are added to it.
    offsets : ndarray
        Candidate course offsets, rad (K; starboard positive).
    factors : ndarray
        Candidate speed factors P (K; 1: cruise).
    speed : float
        Own cruise speed V, m/s.
    length : float
        Own hull length L, m (the parameters' distances are in L).
    targets : Targets
        The M targets now.
    chi_last, factor_last : float
        The offset (rad) and speed factor chosen last (hysteresis).
    p : ColregPlannerParams
        Weights, exponents and horizon (``data/colreg_<kind>.toml``).
    reach : float
        Time to the end of the mission, s: the prediction stops there if it is before the
        horizon (the run ends at the goal; ours, not Johansen's).
    t_return : ndarray, optional
        Return time of each candidate, s (K; inf or None: held over the horizon): after it
        the candidate runs offset 0 at cruise speed (:mod:`.branching`).

    Returns
    -------
    cost : ndarray
        H_k (K).
    dmin : ndarray
        Least predicted distance per candidate and target, m (K, M).
    """
    offsets = np.asarray(offsets, dtype=float)
    factors = np.asarray(factors, dtype=float)
    horizon = p.horizon_lengths * length / speed
    n = max(1, int(math.ceil(min(horizon, reach) / p.prediction_step)))
    times = np.arange(1, n + 1) * p.prediction_step
    k = len(offsets)
    t_r = np.full(k, math.inf) if t_return is None else np.asarray(t_return, dtype=float)
    ox, oy, ovx, ovy = own_paths(
        x, y, psi, psi_goal + offsets, speed * factors, p.turn_rate * factors, times, t_r, psi_goal, speed, p.turn_rate
    )
    f = np.where(offsets >= 0, p.k_chi_starboard, p.k_chi_port) * (offsets / RIGHT_ANGLE) ** 2
    f = (f + p.k_speed * (1.0 - factors)) * branching.held_share(t_r, times[-1])
    change = offsets - chi_last
    g = np.where(change >= 0, p.k_dchi_starboard, p.k_dchi_port) * np.abs(change) / RIGHT_ANGLE
    g = g + p.k_dspeed * np.abs(factors - factor_last)
    g = g + branching.return_change(offsets, factors, t_r, p)
    m = len(targets.x)
    if m == 0:
        return f + g, np.zeros((k, 0))
    tx = targets.x[:, None] + targets.vx[:, None] * times[None, :]  # (M, N)
    ty = targets.y[:, None] + targets.vy[:, None] * times[None, :]
    dx = ox[:, None, :] - tx[None]  # (K, M, N)
    dy = oy[:, None, :] - ty[None]
    d = np.hypot(dx, dy)
    d_safe = targets.d_safe[None, :, None]
    discount = (horizon / times) ** p.p_time  # (N,)
    risk = np.where(d <= d_safe, discount[None, None, :] * (d_safe / np.maximum(d, 1e-3)) ** p.q_distance, 0.0)
    rel = np.hypot(ovx[:, None, :] - targets.vx[None, :, None], ovy[:, None, :] - targets.vy[None, :, None]) / speed
    coll = p.k_coll * np.maximum(rel, p.relative_speed_floor) ** 2
    port = offsets < -1e-9
    moved = branching.moved(offsets, factors)
    waived = targets.hold[None, :] & (~moved[:, None] if p.stand_on_risk_when_moved else True)
    hazard = np.where(waived, 0.0, (coll * risk).max(axis=2))  # (K, M): a held target's risk waits
    ahead = crosses_ahead(ox, oy, tx, ty, targets.vx[:, None], targets.vy[:, None])
    colreg = (
        p.kappa_port * (port[:, None] & targets.port[None, :])
        + p.kappa_ahead * (ahead & targets.ahead[None, :])
        + p.kappa_stand_on * (moved[:, None] & targets.hold[None, :])
    )
    return (hazard + colreg).max(axis=1) + f + g, d.min(axis=2)
