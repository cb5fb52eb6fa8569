"""From the heading controller's output to actuator commands, per actuation.

May touch: math. Pure.

- rudder (ONRT): the PID output is the rudder angle; the shaft turns at cruise speed.
- differential (Otter): the PID output is a yaw moment tau_N; with the surge force
  tau_X = 2 k n_base^2 of the base speed, paper eq. (9) is inverted:
  T_port + T_stbd = tau_X and -l_1 T_port - l_2 T_stbd = tau_N (l_1 = -y, l_2 = +y), then
  n_i = sign(T_i) sqrt(|T_i| / k), with k_pos ahead and k_neg astern.
"""

from __future__ import annotations

import math

from .params import AutonomyParams


def rudder_command(u: float, p: AutonomyParams, shaft_speed: float) -> dict[str, float]:
    """Rudder angle (rad) and shaft speed (rad/s) of an MMG ship."""
    return {"rudder_angle": max(-p.output_limit, min(p.output_limit, u)), "shaft_speed": shaft_speed}


def differential_command(tau_n: float, p: AutonomyParams, base_shaft_speed: float) -> dict[str, float]:
    """Port and starboard shaft speeds (rad/s) for yaw moment ``tau_n`` (N m) at a base speed."""
    tau_x = 2.0 * p.thrust_k_pos * base_shaft_speed * abs(base_shaft_speed)
    t_port = 0.5 * tau_x + tau_n / (2.0 * p.propeller_y)
    t_stbd = 0.5 * tau_x - tau_n / (2.0 * p.propeller_y)

    def shaft(t: float) -> float:
        k = p.thrust_k_pos if t > 0 else p.thrust_k_neg
        n = math.copysign(math.sqrt(abs(t) / k), t)
        return max(p.shaft_speed_min, min(p.shaft_speed_max, n))

    return {"shaft_speed_port": shaft(t_port), "shaft_speed_starboard": shaft(t_stbd)}


def stopped(p: AutonomyParams) -> dict[str, float]:
    """Everything stopped: propellers at rest, rudder amidships."""
    if p.actuation == "rudder":
        return {"rudder_angle": 0.0, "shaft_speed": 0.0}
    return {"shaft_speed_port": 0.0, "shaft_speed_starboard": 0.0}
