"""Two-segment (branching) candidates of the SB-MPC: a course offset and speed held for a time
t_r, then the return to the route at cruise speed (not in the paper; a planner beside it).

May touch: numpy, the paper planner's angle wrap. Pure: candidate sets and predicted headings and speeds, no transport.

Johansen, Perez and Cristofaro 2016 (IEEE T-ITS 17(12), section III) hold each candidate
behaviour (course offset chi, speed factor P) over the whole horizon. A manoeuvre such as "slow
down until the target has drawn ahead, then cross astern of it" is two behaviours in sequence,
which no held candidate represents; branching-course variants of the SB-MPC (a behaviour
changed at a branch time within the horizon) add such sequences. Here each held candidate
other than the route itself (chi = 0, P = 1) is added once more for every return time t_r of
``return_after_lengths`` (own lengths at cruise speed): (chi, P) until t_r, then course offset
0 (the bearing to the active waypoint as it is now) at P = 1. A held candidate has t_r = inf.
Its deviation cost is weighted by the share it holds (:func:`held_share`) and the return's
change is paid up front (:func:`return_change`), so that, the risk aside, returning to the
route now is always the cheapest candidate.
"""

from __future__ import annotations

import math

import numpy as np

from .paper import wrap


def moved(offsets, factors):
    """Whether each candidate (course offset, rad; speed factor) is a manoeuvre: anything but
    the route itself at cruise (offset 0, factor 1). Arrays or scalars alike."""
    return (np.abs(offsets) > 1e-9) | (np.asarray(factors) < 1.0 - 1e-9)


def candidates(offsets: np.ndarray, factors: np.ndarray, returns: np.ndarray) -> tuple[np.ndarray, ...]:
    """Every candidate (offset, speed factor, return time).

    Parameters
    ----------
    offsets : ndarray
        Course offsets, rad (one per held candidate, K0).
    factors : ndarray
        Speed factors (K0).
    returns : ndarray
        Return times t_r, s (R; empty: held candidates only).

    Returns
    -------
    offset, factor, t_return : ndarray
        The K0 held candidates (t_return = inf) first, in their order, then for each held
        candidate other than (0, 1) one per return time (K0 + (K0 - 1) R at most).
    """
    offsets = np.asarray(offsets, dtype=float)
    factors = np.asarray(factors, dtype=float)
    returns = np.asarray(returns, dtype=float)
    manoeuvre = moved(offsets, factors)
    o, f = offsets[manoeuvre], factors[manoeuvre]
    off = np.concatenate((offsets, np.repeat(o, len(returns))))
    fac = np.concatenate((factors, np.repeat(f, len(returns))))
    t_r = np.concatenate((np.full(len(offsets), math.inf), np.tile(returns, len(o))))
    return off, fac, t_r


def headings(psi: float, course, rate, t_return, course2, rate2, times: np.ndarray) -> np.ndarray:
    """Predicted headings, rad (K, N): from ``psi`` (rad) turning at ``rate`` (rad/s, K)
    toward ``course`` (rad, K) until ``t_return`` (s, K; inf: always), then from the heading
    reached there at ``rate2`` toward ``course2`` (rad, K), at the prediction ``times`` (s, N)."""
    course = np.asarray(course, dtype=float)
    k = course.shape
    rate = np.broadcast_to(np.asarray(rate, dtype=float), k)[:, None]
    t_r = np.broadcast_to(np.asarray(t_return, dtype=float), k)[:, None]
    err = wrap(course - psi)[:, None]
    first = psi + np.clip(err, -rate * times[None, :], rate * times[None, :])
    if not np.isfinite(t_r).any():
        return first
    t_r = np.where(np.isfinite(t_r), t_r, 0.0)
    at_return = psi + np.clip(err, -rate * t_r, rate * t_r)  # (K, 1)
    rate2 = np.broadcast_to(np.asarray(rate2, dtype=float), k)[:, None]
    err2 = wrap(np.broadcast_to(np.asarray(course2, dtype=float), k)[:, None] - at_return)
    since = np.maximum(times[None, :] - t_r, 0.0)
    second = at_return + np.clip(err2, -rate2 * since, rate2 * since)
    finite = np.isfinite(np.broadcast_to(np.asarray(t_return, dtype=float), k))[:, None]
    return np.where(finite & (times[None, :] > t_r), second, first)


def speeds(speed, t_return, speed2, times: np.ndarray) -> np.ndarray:
    """Predicted speeds, m/s (K, N): ``speed`` (K) until ``t_return`` (s, K), then ``speed2`` (K)."""
    speed = np.asarray(speed, dtype=float)
    t_r = np.broadcast_to(np.asarray(t_return, dtype=float), speed.shape)[:, None]
    s2 = np.broadcast_to(np.asarray(speed2, dtype=float), speed.shape)[:, None]
    return np.where(times[None, :] > t_r, s2, speed[:, None])


def held_share(t_return: np.ndarray, span: float) -> np.ndarray:
    """The share of the prediction span (s) each candidate holds its first behaviour: t_r /
    span, at most 1 (a held candidate: 1). Johansen's deviation cost f of a behaviour is
    weighted by it (ours): a candidate that returns costs its offset only while it holds it."""
    return np.clip(np.asarray(t_return, dtype=float) / max(span, 1e-9), 0.0, 1.0)


def return_change(offsets: np.ndarray, factors: np.ndarray, t_return: np.ndarray, p) -> np.ndarray:
    """Johansen's hysteresis g of the return itself (ours), 0 for a held candidate: the change
    from (chi, P) back to (0, 1), k_dchi |chi| / 90 deg (to port when chi > 0) + k_dP (1 - P).
    Without it a returning candidate would be chosen again at every decision (its return
    always ahead) and hold its offset for good at a fraction of its deviation cost."""
    offsets = np.asarray(offsets, dtype=float)
    k_chi = np.where(offsets > 0, p.k_dchi_port, p.k_dchi_starboard)  # back from starboard is to port
    g = k_chi * np.abs(offsets) / (math.pi / 2) + p.k_dspeed * (1.0 - np.asarray(factors, dtype=float))
    return np.where(np.isfinite(np.asarray(t_return, dtype=float)), g, 0.0)
