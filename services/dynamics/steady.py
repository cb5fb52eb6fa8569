"""The steady shaft speed of straight running at a given surge speed, from a vessel's own model.

May touch: the vessel's model kernels (called, not changed), scipy's root finder. Pure: no
Zenoh, no clock.

A target ship starts at its stated speed with the shaft that keeps it (docs/traffic.md):
the shaft speed n (rad/s; both shafts alike for a twin-shaft vessel)
solving u_dot(u, n) = 0 with v = r = 0 and the rudder amidships, on the model's own
kinetics, so the relation is each model's (the MMG propeller and hull resistance of the ONRT
and the KVLCC2, Fossen's Otter), not a table.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .state import ACT, N_STATES, U
from .vessel import Vessel


def _surge_rate(vessel: Vessel, speed: float, shaft: float) -> float:
    x = np.zeros(N_STATES)
    x[U] = speed
    cmd = np.array([0.0 if f == "rudder_angle" else shaft for f in vessel.fields])
    x[ACT : ACT + len(cmd)] = cmd
    out = np.zeros(N_STATES)
    vessel.model.kinetics(x, cmd, vessel._c, out)
    return float(out[U])


def steady_shaft(vessel: Vessel, speed: float) -> dict[str, float]:
    """The actuator values (command field -> value; rad, rad/s) that hold ``speed`` (m/s)
    in straight running: rudder amidships, the shaft speed with zero surge acceleration.

    Raises
    ------
    ValueError
        If no shaft speed within the model's limits holds ``speed``.
    """
    shaft_fields = [i for i, f in enumerate(vessel.fields) if f != "rudder_angle"]
    high = float(min(vessel.high[i] for i in shaft_fields))
    if speed <= 0:
        n = 0.0
    else:
        f = lambda n: _surge_rate(vessel, speed, n)  # noqa: E731
        if f(high) < 0:
            raise ValueError(f"{vessel.kind}: no shaft speed up to {high:g} rad/s holds {speed:g} m/s")
        n = float(brentq(f, 0.0, high, xtol=1e-9))
    return {name: (0.0 if name == "rudder_angle" else n) for name in vessel.fields}
