"""Fixed-step integrators of every vessel model: RK4 (default) and forward Euler.

May touch: the model module it is given (its compiled kernels, and its source file, read for
the name of its cache entry), :mod:`shipsim.common.jit`. No Zenoh, no clock.

Both step the whole state ``[eta, nu, actuators]`` (layout: :mod:`.state`) with the input
held over the step. A model is three compiled functions of its module (docs/howto/vessel-model.md):
``kinetics(x, u, c, out)`` writes nu_dot and the actuator derivatives into
``out[NU:N_STATES]``, ``pose_rate(x, out)`` writes eta_dot into ``out[ETA:NU]``, and
``actuator_step(x, u, c, dt)`` applies the discrete actuator dynamics that are not smooth
(the MMG rudder servo's rate limit) between steps.

- ``rk4``: the classical fourth-order Runge-Kutta step.
- ``euler``: forward Euler as Fossen's simulator does it: velocities and actuator states
  first, then the pose with the *updated* velocities (eta_{k+1} = eta_k + h J(eta_k)
  nu_{k+1}), i.e. semi-implicit Euler. This is what makes the Otter agree with Fossen's
  own trajectories.

:func:`for_model` compiles :func:`integrate` once per model with that model's kernels as
its globals, so each model gets its own machine code, cached on disk like every kernel
(numba does not cache a function that receives compiled functions as arguments, and typing
such arguments costs ~4 us each per call).
"""

from __future__ import annotations

import hashlib
import types
from functools import cache
from pathlib import Path

import numpy as np

from shipsim.common.jit import njit
from .state import NU

RK4, EULER = 0, 1
METHODS = {"rk4": RK4, "euler": EULER}


def kinetics(x, u, c, out):  # placeholder global: :func:`for_model` binds the model's own
    raise NotImplementedError("integrate() runs only as compiled by for_model(model)")


pose_rate = actuator_step = kinetics


def integrate(method, x0, u, c, dt, steps):
    """Advance ``x0`` by ``steps`` steps of ``dt`` seconds with input ``u`` held.

    The template of :func:`for_model`: ``kinetics``, ``pose_rate`` and ``actuator_step``
    are the model's kernels there.

    Parameters
    ----------
    method : int
        RK4 or EULER.
    x0 : ndarray, shape (N_STATES,)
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
        actuator_step(x, u, c, dt)
        if method == RK4:
            kinetics(x, u, c, k1)
            pose_rate(x, k1)
            for i in range(n):
                y[i] = x[i] + 0.5 * dt * k1[i]
            kinetics(y, u, c, k2)
            pose_rate(y, k2)
            for i in range(n):
                y[i] = x[i] + 0.5 * dt * k2[i]
            kinetics(y, u, c, k3)
            pose_rate(y, k3)
            for i in range(n):
                y[i] = x[i] + dt * k3[i]
            kinetics(y, u, c, k4)
            pose_rate(y, k4)
            for i in range(n):
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        else:
            kinetics(x, u, c, k1)
            for i in range(NU, n):
                x[i] += dt * k1[i]
            pose_rate(x, k1)
            for i in range(NU):
                x[i] += dt * k1[i]
    return x


@cache
def for_model(model: types.ModuleType):
    """:func:`integrate` compiled with the kernels of ``model`` (a model module).

    The copy is named after the module and a hash of its source file, so its on-disk cache
    entry is its own and a changed model (even one outside shipsim) is compiled afresh.
    """
    source = getattr(model, "__file__", None)
    digest = hashlib.sha256(Path(source).read_bytes() if source else model.__name__.encode()).hexdigest()[:12]
    name = f"integrate_{model.__name__.replace('.', '_')}_{digest}"
    code = integrate.__code__.replace(co_name=name, co_qualname=name)
    env = {**globals(), "kinetics": model.kinetics, "pose_rate": model.pose_rate, "actuator_step": model.actuator_step}
    fn = types.FunctionType(code, env, name)
    fn.__doc__ = integrate.__doc__
    return njit(fn)
