"""Heading PID, paper eqs. (17)-(18): e = psi_d - psi, u = kp e + ki int(e) dt + kd de/dt.

May touch: nothing (pure). The error is wrapped to (-pi, pi] (turn the short way); the
integral stops growing while the output is saturated in the error's direction and is
clamped to ``integral_limit`` (anti-windup).
"""

from __future__ import annotations

from shipsim.common.geometry import wrap_angle as wrap


class HeadingPID:
    """PID on the heading error (output in the actuator's unit: rad of rudder, or N m).

    Parameters
    ----------
    kp, ki, kd : float
        Gains per rad, per rad s, per rad/s.
    limit : float
        Output saturation (symmetric).
    integral_limit : float
        Largest |ki * integral| allowed, same unit as the output.
    """

    def __init__(self, kp: float, ki: float, kd: float, limit: float, integral_limit: float) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.limit = limit
        self.integral_limit = integral_limit
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.prev_error: float | None = None

    def update(self, error: float, dt: float) -> float:
        """One control step with heading error ``error`` (rad, wrapped here) over ``dt`` s."""
        e = wrap(error)
        de = 0.0 if self.prev_error is None or dt <= 0 else wrap(e - self.prev_error) / dt
        self.prev_error = e
        trial = self.integral + e * dt
        u = self.kp * e + self.ki * trial + self.kd * de
        if abs(u) <= self.limit or (u > 0) != (e > 0):  # integrate unless pushing further into saturation
            self.integral = trial
        if self.ki:
            cap = self.integral_limit / abs(self.ki)
            self.integral = max(-cap, min(cap, self.integral))
        u = self.kp * e + self.ki * self.integral + self.kd * de
        return max(-self.limit, min(self.limit, u))

    def heading(self, psi_d: float, psi: float, dt: float) -> float:
        """One control step toward desired heading ``psi_d`` from heading ``psi`` (rad): eq. (17)
        e = psi_d - psi, then :meth:`update`."""
        return self.update(psi_d - psi, dt)
