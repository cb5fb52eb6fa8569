"""Standard manoeuvres and their metrics (IMO MSC.137(76)): schedules, turning circle, zigzag.

May touch: a :class:`~.vessel.Vessel` and numpy. No files, no Zenoh: the CLI writes files.

A run returns a :class:`Trajectory` (one row per sample: time, eta, nu with psi continuous
rather than wrapped, and the actual actuator states); the metric functions read only
that, so they apply equally to trajectories from other simulators.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .state import ACT, N_STATES, U
from .vessel import STATE_NAMES, Vessel


@dataclass
class Trajectory:
    """Samples of a run: ``columns`` names the columns of ``data`` (t first)."""

    columns: tuple[str, ...]
    data: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


class _Recorder:
    def __init__(self, vessel: Vessel) -> None:
        self.vessel = vessel
        self.columns = ("t", *STATE_NAMES, *vessel.fields)
        self.rows: list[list[float]] = []

    def record(self, t: float) -> None:
        self.rows.append([t, *self.vessel.x[:N_STATES].tolist()])

    def trajectory(self) -> Trajectory:
        return Trajectory(self.columns, np.array(self.rows))


def _steps_per(vessel: Vessel, seconds: float, what: str) -> int:
    n = round(seconds / vessel.dt)
    if n < 1 or abs(n * vessel.dt - seconds) > 1e-9 * max(seconds, 1.0):
        raise ValueError(f"{what} {seconds} s is not a positive multiple of the step {vessel.dt} s")
    return n


def run_schedule(
    vessel: Vessel, schedule: list[tuple[float, dict[str, float]]], duration: float, sample: float
) -> Trajectory:
    """Piecewise-constant commands: each ``(t, command)`` holds until the next ``t``.

    Command changes take effect at the first integration step at or after their time.
    """
    rec = _Recorder(vessel)
    per_sample = _steps_per(vessel, sample, "--sample")
    total = round(duration / vessel.dt)
    times = [round(t / vessel.dt) for t, _ in schedule]
    k = 0
    active = -1
    rec.record(0.0)
    while k < total:
        while active + 1 < len(schedule) and times[active + 1] <= k:
            active += 1
            vessel.command(schedule[active][1])
        next_change = times[active + 1] if active + 1 < len(schedule) else total
        next_sample = (k // per_sample + 1) * per_sample
        n = max(1, min(next_change, next_sample, total) - k)
        vessel.step(n * vessel.dt)
        k += n
        if k % per_sample == 0:
            rec.record(k * vessel.dt)
    return rec.trajectory()


def approach(vessel: Vessel, speed: float | None = None, shaft_speed: float | None = None) -> float:
    """Put an MMG ship in steady straight running at its approach shaft speed.

    The steady surge speed is solved from u_dot = 0 (v = r = 0, rudder amidships); it is
    the approach speed only where the parameter set self-propels there. Returns it, m/s.
    """
    p = vessel.parameters.values
    n = p.approach_shaft_speed if shaft_speed is None else shaft_speed
    u_cmd = np.array([0.0, n])

    def u_dot(u: float) -> float:
        x = np.zeros(N_STATES)
        x[U], x[ACT + vessel.fields.index("shaft_speed")] = u, n
        out = np.zeros(N_STATES)
        vessel.model.kinetics(x, u_cmd, vessel._c, out)
        return float(out[U])

    u0 = speed if speed is not None else brentq(u_dot, 1e-3, 10 * p.approach_speed)
    vessel.x[:] = 0.0
    vessel.set_state(u=u0, rudder_angle=0.0, shaft_speed=n)
    vessel.command({"rudder_angle": 0.0, "shaft_speed": n})
    return u0


def turning_circle(vessel: Vessel, rudder_deg: float, duration: float, sample: float) -> Trajectory:
    """From steady straight running, rudder to ``rudder_deg`` at t = 0 (positive: starboard)."""
    n = vessel.parameters.values.approach_shaft_speed
    return run_schedule(vessel, [(0.0, {"rudder_angle": math.radians(rudder_deg), "shaft_speed": n})], duration, sample)


def zigzag(
    vessel: Vessel, rudder_deg: float, heading_deg: float, duration: float, sample: float
) -> tuple[Trajectory, list[float]]:
    """Zigzag rudder_deg/heading_deg, first to starboard if rudder_deg > 0.

    Returns the trajectory and the times of the rudder executes (first at t = 0).
    """
    n = vessel.parameters.values.approach_shaft_speed
    per_sample = _steps_per(vessel, sample, "--sample")
    rec = _Recorder(vessel)
    psi0 = vessel.x[5]
    sign = 1.0 if rudder_deg > 0 else -1.0
    a, b = math.radians(abs(rudder_deg)), math.radians(abs(heading_deg))
    executes = [0.0]
    vessel.command({"rudder_angle": sign * a, "shaft_speed": n})
    rec.record(0.0)
    for k in range(1, round(duration / vessel.dt) + 1):
        vessel.step(vessel.dt)
        change = sign * (vessel.x[5] - psi0)
        side = 1.0 if len(executes) % 2 == 1 else -1.0  # rudder to starboard(+1)/port(-1) of `sign`
        if side * change >= b:
            executes.append(k * vessel.dt)
            vessel.command({"rudder_angle": -side * sign * a, "shaft_speed": n})
        if k % per_sample == 0:
            rec.record(k * vessel.dt)
    return rec.trajectory(), executes


# --------------------------------------------------------------------------- metrics


def _at_heading_change(traj: Trajectory, angle: float) -> int | None:
    change = np.abs(traj["psi"] - traj["psi"][0])
    idx = np.nonzero(change >= angle)[0]
    return int(idx[0]) if idx.size else None


def _interp(traj: Trajectory, name: str, angle: float, values: np.ndarray) -> float | None:
    i = _at_heading_change(traj, angle)
    if i is None:
        return None
    if i == 0:
        return float(values[0])
    change = np.abs(traj["psi"] - traj["psi"][0])
    f = (angle - change[i - 1]) / (change[i] - change[i - 1])
    return float(values[i - 1] + f * (values[i] - values[i - 1]))


def turning_metrics(traj: Trajectory, length: float) -> dict:
    """Advance, transfer, tactical diameter, steady turning radius, speed loss.

    Distances in m and in ship lengths (``*_L``); advance and transfer at 90 degrees of
    heading change, tactical diameter at 180; the steady radius is U/|r| averaged over the
    last 10 % of the run once past 360 degrees (None if the run is shorter).
    """
    psi0 = traj["psi"][0]
    dx, dy = traj["x"] - traj["x"][0], traj["y"] - traj["y"][0]
    along = dx * math.cos(psi0) + dy * math.sin(psi0)
    across = np.abs(-dx * math.sin(psi0) + dy * math.cos(psi0))
    speed = np.hypot(traj["u"], traj["v"])
    out: dict = {
        "advance_m": _interp(traj, "along", math.pi / 2, along),
        "transfer_m": _interp(traj, "across", math.pi / 2, across),
        "tactical_diameter_m": _interp(traj, "across", math.pi, across),
        "time_to_90deg_s": _interp(traj, "t", math.pi / 2, traj["t"]),
        "time_to_180deg_s": _interp(traj, "t", math.pi, traj["t"]),
    }
    i360 = _at_heading_change(traj, 2 * math.pi)
    if i360 is not None:
        tail = slice(max(i360, int(0.9 * len(traj.data))), None)
        r = np.abs(traj["r"][tail])
        out["steady_turning_radius_m"] = float(np.mean(speed[tail] / r))
        out["steady_speed_m_s"] = float(np.mean(speed[tail]))
        out["speed_loss"] = 1.0 - out["steady_speed_m_s"] / float(speed[0])
        out["steady_yaw_rate_deg_s"] = float(np.degrees(np.mean(r)))
    else:
        out.update(steady_turning_radius_m=None, steady_speed_m_s=None, speed_loss=None, steady_yaw_rate_deg_s=None)
    out["approach_speed_m_s"] = float(speed[0])
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_turning_radius_m"):
        out[key.replace("_m", "_L")] = None if out[key] is None else out[key] / length
    return out


def zigzag_metrics(
    traj: Trajectory, executes: list[float], heading_deg: float, length: float, approach_speed: float
) -> dict:
    """First and second overshoot angles (deg), time to second execute (s, and
    non-dimensional t U / L)."""
    b = abs(heading_deg)
    change = np.degrees(traj["psi"] - traj["psi"][0])
    sign = 1.0 if len(executes) < 2 or np.interp(executes[1], traj["t"], change) > 0 else -1.0
    change = sign * change
    t = traj["t"]
    out: dict = {"time_to_second_execute_s": executes[1] if len(executes) > 1 else None}
    for label, start, stop, direction in (("first", 1, 2, 1.0), ("second", 2, 3, -1.0)):
        if len(executes) > stop:
            window = (t >= executes[start]) & (t <= executes[stop])
            peak = np.max(direction * change[window])
            out[f"{label}_overshoot_deg"] = float(peak - b)
        else:
            out[f"{label}_overshoot_deg"] = None
    if out["time_to_second_execute_s"] is not None:
        out["time_to_second_execute_L"] = out["time_to_second_execute_s"] * approach_speed / length
    else:
        out["time_to_second_execute_L"] = None
    out["executes_s"] = executes
    out["approach_speed_m_s"] = approach_speed
    return out
