"""A smoothed heading controller (not in the paper; beside the exact PID of :mod:`.pid`).

May touch: nothing (pure). The gains are the paper PID's (eqs. 17-18); three standard
measures against command chatter (Astrom & Hagglund, *Advanced PID Control*, ISA 2006,
sections 3.3-3.5; Astrom & Murray, *Feedback Systems*, 2nd ed. 2021, section 11.3):

1. a setpoint filter: the desired heading the loop follows moves toward the planner's
   psi_d at most ``setpoint_rate`` rad/s (the planner's psi_d jumps from bearing to bearing);
2. derivative on the measurement, not on the error (setpoint weight c = 0), low-pass
   filtered with time constant ``derivative_tau``: a setpoint step gives no derivative kick;
3. an output rate limit of ``output_rate`` per s (and the output saturation).

The integral has the same anti-windup as the paper PID: it stops growing while the output is
saturated in the error's direction and is clamped to ``integral_limit``.
"""

from __future__ import annotations

from shipsim.common.geometry import wrap_angle as wrap


class SmoothHeadingPID:
    """Heading controller with a setpoint filter, filtered derivative on measurement and an
    output rate limit (output in the actuator's unit: rad of rudder, or N m).

    Parameters
    ----------
    kp, ki, kd : float
        Gains per rad, per rad s, per rad/s (the paper PID's).
    limit : float
        Output saturation (symmetric).
    integral_limit : float
        Largest |ki * integral|, same unit as the output.
    setpoint_rate : float
        Fastest change of the filtered desired heading, rad/s.
    derivative_tau : float
        Time constant of the yaw-rate filter, s.
    output_rate : float
        Fastest change of the output, its unit per s.
    """

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        limit: float,
        integral_limit: float,
        *,
        setpoint_rate: float,
        derivative_tau: float,
        output_rate: float,
    ) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.limit = limit
        self.integral_limit = integral_limit
        self.setpoint_rate = setpoint_rate
        self.derivative_tau = derivative_tau
        self.output_rate = output_rate
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0
        self.reference: float | None = None
        self.prev_psi: float | None = None
        self.rate = 0.0
        self.output: float | None = None

    def heading(self, psi_d: float, psi: float, dt: float) -> float:
        """One control step toward desired heading ``psi_d`` from heading ``psi`` (rad) over ``dt`` s."""
        if self.reference is None:
            self.reference = psi  # start from where the vessel points: no step at the first call
        if dt > 0:
            step = self.setpoint_rate * dt
            self.reference = wrap(self.reference + max(-step, min(step, wrap(psi_d - self.reference))))
            if self.prev_psi is not None:
                measured = wrap(psi - self.prev_psi) / dt
                a = dt / (self.derivative_tau + dt)  # first-order low-pass, backward Euler
                self.rate += a * (measured - self.rate)
        self.prev_psi = psi
        e = wrap(self.reference - psi)
        trial = self.integral + e * dt
        u = self.kp * e + self.ki * trial - self.kd * self.rate
        if abs(u) <= self.limit or (u > 0) != (e > 0):  # integrate unless pushing further into saturation
            self.integral = trial
        if self.ki:
            cap = self.integral_limit / abs(self.ki)
            self.integral = max(-cap, min(cap, self.integral))
        u = max(-self.limit, min(self.limit, self.kp * e + self.ki * self.integral - self.kd * self.rate))
        if self.output is not None and dt > 0:
            step = self.output_rate * dt
            u = max(self.output - step, min(self.output + step, u))
        self.output = u
        return u
