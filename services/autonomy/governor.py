"""The safety governor: a speed limit under which the vessel can stop or turn away within the
free range its LiDAR sees, for any planner (not in the paper: a layer beside it).

May touch: numpy. Pure: one scan, the desired heading and the surge speed in, one limit out.

The free range in a direction is the distance the hull can run along it before its swept
corridor (half width ``half_width``: half the beam and a side margin) meets a LiDAR return,
less the distance from the sensor to the bow. The vessel needs, at speed v, the distance

    need(v) = v t_r + min(s_stop(v), s_turn)

to react (``reaction_time`` t_r: a control period and the actuators' lag) and then either
stop (``s_stop``, a table measured on the vessel's own dynamics model: the Otter full astern,
an ahead-only MMG ship by coasting with its propeller stopped, to ``stopped_speed``) or turn
away by 90 degrees at full helm (``s_turn``, the advance, measured the same way). Turning away
counts only where there is room for it: on one side or the other the chord of the 90 degree
turn (from here to ``turn_advance`` ahead and ``turn_transfer`` across) is free for its length
and ``buffer``; otherwise (a bay, a channel narrower than the turn) only stopping counts. The limit
is the highest speed with need(v) + ``buffer`` within the free range both along the heading
and along the desired heading (where the vessel is turning to); with no direction at all
(the heading, the desired heading, or any ray's bearing) whose free range holds ``buffer``
plus the need at ``creep_speed``, the vessel is boxed in and the limit is zero (stop and hold).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Why the limit is what it is (Guidance ``limit_reason``).
REASONS = ("clear", "range_ahead", "range_desired", "no_safe_bearing")


@dataclass(frozen=True)
class Limit:
    """One step's speed limit.

    Attributes
    ----------
    speed : float
        Highest surge speed allowed, m/s (``max_speed`` when nothing limits it).
    reason : str
        ``clear`` (not limiting), ``range_ahead`` (the free range along the heading),
        ``range_desired`` (along the desired heading) or ``no_safe_bearing`` (stop).
    free_range : float
        The free range that set the limit (the smaller of the two), m; ``inf`` if none seen.
    """

    speed: float
    reason: str
    free_range: float


def free_ranges(
    ranges: np.ndarray, bearings: np.ndarray, directions: np.ndarray, half_width: float, bow: float
) -> np.ndarray:
    """Free range along each body-frame direction (rad), m: the least along-track distance of a
    return whose lateral offset from the direction's line is within ``half_width`` m, less
    ``bow`` m; ``inf`` where no return lies in the corridor. A return nearer than the sensor's
    minimum (-inf) blocks every direction (range 0)."""
    r = np.asarray(ranges, dtype=float)
    directions = np.atleast_1d(np.asarray(directions, dtype=float))
    if np.any(np.isneginf(r)):
        return np.zeros(len(directions))
    hit = np.isfinite(r)
    if not hit.any():
        return np.full(len(directions), np.inf)
    px, py = r[hit] * np.cos(bearings[hit]), r[hit] * np.sin(bearings[hit])
    c, s = np.cos(directions)[:, None], np.sin(directions)[:, None]
    along = c * px + s * py
    lateral = np.abs(-s * px + c * py)
    blocked = (lateral <= half_width) & (along > 0.0)
    free = np.where(blocked, along, np.inf).min(axis=1) - bow
    return np.maximum(free, 0.0)


def need(speeds: np.ndarray, g, can_turn: bool = True) -> np.ndarray:
    """Distance needed at each speed (m/s) to react and then stop or (``can_turn``) turn away, m."""
    v = np.asarray(speeds, dtype=float)
    stop = np.interp(v, g.speeds, g.stop_distances, right=np.inf)
    return v * g.reaction_time + (np.minimum(stop, g.turn_advance) if can_turn else stop)


def fastest_within(distance: float, g, can_turn: bool = True) -> float:
    """The highest speed (m/s, at most ``max_speed``) whose need plus ``buffer`` fits in
    ``distance`` m (need grows with speed; solved on a fine speed grid, then refined)."""
    room = distance - g.buffer
    if not room > 0:
        return 0.0
    if need(np.array([g.max_speed]), g, can_turn)[0] <= room:  # the common case: nothing near
        return float(g.max_speed)
    grid = np.linspace(0.0, g.max_speed, 257)
    ok = need(grid, g, can_turn) <= room
    if ok.all():
        return float(g.max_speed)
    k = int(np.argmin(ok))  # first speed that does not fit
    if k == 0:
        return 0.0
    lo, hi = grid[k - 1], grid[k]
    for _ in range(20):  # bisection between the last fitting and the first failing speed
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if need(np.array([mid]), g, can_turn)[0] <= room else (lo, mid)
    return float(lo)


def room_to_turn(ranges: np.ndarray, bearings: np.ndarray, g) -> bool:
    """Whether a 90 degree turn to port or starboard has room: the chord from here to its end
    (``turn_advance`` ahead, ``turn_transfer`` across) is free for its length and ``buffer``."""
    angle = np.arctan2(g.turn_transfer, g.turn_advance)
    chord = float(np.hypot(g.turn_advance, g.turn_transfer))
    free = free_ranges(ranges, bearings, np.array([angle, -angle]), g.half_width, g.bow)
    return bool(np.any(free + g.bow >= chord + g.buffer))


def speed_limit(ranges: np.ndarray, bearings: np.ndarray, desired: float, g) -> Limit:
    """The speed limit of one step.

    Parameters
    ----------
    ranges, bearings : ndarray
        The scan: range per ray (m; +inf no return, -inf nearer than the minimum) and its
        body-frame bearing (rad, positive to starboard).
    desired : float
        The planner's desired heading relative to the current one, rad.
    g : GovernorParams
        The vessel's governor parameters.

    Returns
    -------
    Limit
    """
    bearings = np.asarray(bearings, dtype=float)
    d_ahead, d_desired = free_ranges(ranges, bearings, np.array([0.0, desired]), g.half_width, g.bow)
    creep = need(np.array([g.creep_speed]), g)[0] + g.buffer
    # boxed in when no direction has room for the creep speed: the heading or the desired one,
    # else every ray's bearing (the full check only when both of those are short)
    if not (
        d_ahead >= creep
        or d_desired >= creep
        or len(bearings)
        and np.any(free_ranges(ranges, bearings, bearings, g.half_width, g.bow) >= creep)
    ):
        return Limit(0.0, "no_safe_bearing", float(min(d_ahead, d_desired)))
    turn = room_to_turn(ranges, bearings, g)
    v_ahead, v_desired = fastest_within(d_ahead, g, turn), fastest_within(d_desired, g, turn)
    if v_ahead >= g.max_speed and v_desired >= g.max_speed:
        return Limit(float(g.max_speed), "clear", float(min(d_ahead, d_desired)))
    if v_ahead <= v_desired:
        return Limit(v_ahead, "range_ahead", float(d_ahead))
    return Limit(v_desired, "range_desired", float(d_desired))


def shaft_for(speed: float, g, cruise_shaft: float) -> float:
    """The shaft speed (rad/s) whose steady surge speed is ``speed`` (the model's table);
    ``cruise_shaft`` at or above the cruise speed, so an unlimited vessel runs as without
    the governor."""
    if speed >= g.max_speed:
        return cruise_shaft
    return float(min(cruise_shaft, np.interp(speed, g.speeds, g.steady_shafts)))
