"""Fixed-step integrators of every vessel model: RK4 (default) and forward Euler.

May touch: the model kernels (compiled together by :mod:`.jit`).

Both step the whole state ``[eta, nu, actuators]`` with the input held over the step.

- ``rk4``: the classical fourth-order Runge-Kutta step.
- ``euler``: forward Euler as Fossen's simulator does it: velocities and actuator states
  first, then the pose with the *updated* velocities (eta_{k+1} = eta_k + h J(eta_k)
  nu_{k+1}), i.e. semi-implicit Euler. This is what makes the Otter agree with Fossen's
  own trajectories.

Discrete actuator dynamics that are not smooth (the MMG rudder servo's rate limit) act
between steps through :func:`mmg.servo`.
"""

from __future__ import annotations

import numpy as np

from . import mmg, otter
from shipsim.common.jit import njit
from .kinematics import eta_dot

OTTER, MMG = 0, 1
RK4, EULER = 0, 1
METHODS = {"rk4": RK4, "euler": EULER}


@njit
def kinematics(model, x, out):
    """eta_dot into ``out[0:6]``. The MMG models have no heave or pitch: z and theta stay
    0, so the zyx kinematics reduce to phi_dot = p, psi_dot = r cos(phi),
    x_dot = u cos(psi) - v cos(phi) sin(psi), y_dot = u sin(psi) + v cos(phi) cos(psi)."""
    eta_dot(x[0:6], x[6:12], out)
    if model == MMG:
        out[2] = 0.0
        out[4] = 0.0


@njit
def derivatives(model, x, u, c, out):
    """xdot = f(x, u) of ``model`` (OTTER or MMG) into ``out``."""
    if model == OTTER:
        otter.kinetics(x, u, c, out)
    else:
        mmg.kinetics(x, u, c, out)
    kinematics(model, x, out)


@njit
def integrate(model, method, x0, u, c, dt, steps):
    """Advance ``x0`` by ``steps`` steps of ``dt`` seconds with input ``u`` held.

    Parameters
    ----------
    model : int
        OTTER or MMG.
    method : int
        RK4 or EULER.
    x0 : ndarray
        Initial state (not modified).
    u : ndarray
        Commanded actuator values (saturated by the caller).
    c : ndarray
        Model constants.
    dt : float
        Step, s.
    steps : int
        Number of steps.

    Returns
    -------
    ndarray
        The state after ``steps * dt`` seconds.
    """
    x = x0.copy()
    n = x.shape[0]
    k1 = np.zeros(n)
    k2 = np.zeros(n)
    k3 = np.zeros(n)
    k4 = np.zeros(n)
    y = np.zeros(n)
    for _ in range(steps):
        if model == MMG:
            mmg.servo(x, u, c, dt)
        if method == RK4:
            derivatives(model, x, u, c, k1)
            for i in range(n):
                y[i] = x[i] + 0.5 * dt * k1[i]
            derivatives(model, y, u, c, k2)
            for i in range(n):
                y[i] = x[i] + 0.5 * dt * k2[i]
            derivatives(model, y, u, c, k3)
            for i in range(n):
                y[i] = x[i] + dt * k3[i]
            derivatives(model, y, u, c, k4)
            for i in range(n):
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        else:
            derivatives(model, x, u, c, k1)
            for i in range(6, n):
                x[i] += dt * k1[i]
            kinematics(model, x, k1)
            for i in range(6):
                x[i] += dt * k1[i]
    return x
