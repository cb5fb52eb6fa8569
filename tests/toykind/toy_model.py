"""A toy vessel model for tests/test_vessel_kind.py: first-order surge and yaw (Nomoto).

May touch: numpy, math (kernels compiled by shipsim.common.jit).

    T_u u_dot = k_u n - u                  (surge: speed follows the shaft speed)
    T_r r_dot = K u delta - r              (yaw: first-order Nomoto, gain proportional to u)

with an instantaneous rudder and shaft (actuator states = the saturated commands). The
shape of the first-order Nomoto model: K. Nomoto et al., "On the steering qualities of
ships", International Shipbuilding Progress 4 (1957). Not a ship anyone built: it exists to
show that a vessel kind is one registry entry, one model module and one parameter file.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from shipsim.common.jit import njit
from shipsim.services.dynamics.kinematics import eta_dot
from shipsim.services.dynamics.params import ParamsBase
from shipsim.services.dynamics.state import ACT, ETA, NU, R, THETA, U, Z


class Params(ParamsBase):
    """Parameters of the toy model."""

    length: float = Field(gt=0)
    """Hull length, m."""
    beam: float = Field(gt=0)
    """Hull beam, m."""
    k_u: float = Field(gt=0)
    """Steady surge speed per shaft speed, m/s per rad/s."""
    t_u: float = Field(gt=0)
    """Surge time constant, s."""
    gain_k: float = Field(gt=0)
    """Nomoto gain per surge speed, 1/m (steady r = K u delta)."""
    t_r: float = Field(gt=0)
    """Yaw time constant, s."""
    rudder_max_deg: float = Field(gt=0, le=90)
    """Rudder limit, degrees."""
    shaft_speed_max: float = Field(gt=0)
    """Highest shaft speed, rad/s."""
    dt: float = Field(gt=0)
    """Integration step, s."""


_KU, _TU, _K, _TR, _DMAX, _NMAX = range(6)


def constants(p: Params) -> np.ndarray:
    """The kernel's constants."""
    return np.array([p.k_u, p.t_u, p.gain_k, p.t_r, math.radians(p.rudder_max_deg), p.shaft_speed_max])


def command_limits(p: Params) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of [rudder angle (rad), shaft speed (rad/s)]."""
    dmax = math.radians(p.rudder_max_deg)
    return np.array([-dmax, 0.0]), np.array([dmax, p.shaft_speed_max])


@njit
def actuator_step(x, u, c, dt):
    """Instantaneous actuators: the states are the commands."""
    x[ACT] = u[0]
    x[ACT + 1] = u[1]


@njit
def pose_rate(x, out):
    """Planar kinematics (z and theta stay 0)."""
    eta_dot(x[ETA:NU], x[NU:ACT], out)
    out[Z] = 0.0
    out[THETA] = 0.0


@njit
def kinetics(x, u, c, out):
    """nu_dot and the (zero) actuator rates into ``out[NU:]``."""
    for i in range(NU, out.shape[0]):
        out[i] = 0.0
    out[U] = (c[_KU] * x[ACT + 1] - x[U]) / c[_TU]
    out[R] = (c[_K] * x[U] * x[ACT] - x[R]) / c[_TR]
