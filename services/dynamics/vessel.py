"""A simulated vessel: a model, its parameters, its state, and saturated commands.

May touch: the model modules and the integrator. No Zenoh, no files, no clock.

:class:`Vessel` is what the dynamics service and ``shipsim maneuver`` drive: ``command()``
checks and saturates actuator commands (NaN/Inf rejected, out-of-range values clipped and
counted), ``step(duration)`` integrates with the model's fixed step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import integrators, mmg, otter, params

#: Vessel kinds: parameter class, constants builder, integrator model id, command fields.
KINDS = {
    "otter": (otter.OtterParams, otter.constants, integrators.OTTER, ("shaft_speed_port", "shaft_speed_starboard")),
    "onrt": (mmg.MMGParams, mmg.constants, integrators.MMG, ("rudder_angle", "shaft_speed")),
    "kvlcc2": (mmg.MMGParams, mmg.constants, integrators.MMG, ("rudder_angle", "shaft_speed")),
}
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


class CommandError(ValueError):
    """A command that cannot be applied (NaN, Inf, wrong fields)."""


def load_params(kind: str, path=None, overrides=None) -> params.ParameterSet:
    """Load the parameter file of ``kind`` (built-in unless ``path``), with overrides."""
    if kind not in KINDS:
        raise params.ParamsError(f"unknown vessel kind {kind!r}; one of {', '.join(KINDS)}")
    return params.load(kind, KINDS[kind][0], path, overrides)


def command_limits(kind: str, p) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) physical limits of each command field, rad and rad/s."""
    if KINDS[kind][2] == integrators.OTTER:
        n_max, n_min = otter.shaft_limits(p)
        return np.array([n_min, n_min]), np.array([n_max, n_max])
    dmax = math.radians(p.rudder_max_deg)
    return np.array([-dmax, 0.0]), np.array([dmax, p.shaft_speed_max])


@dataclass
class Vessel:
    """One vessel being simulated.

    Parameters
    ----------
    kind : str
        ``otter``, ``onrt`` or ``kvlcc2``.
    parameters : ParameterSet
        From :func:`load_params`.
    method : {"rk4", "euler"}
        Integrator.
    dt : float or None
        Integration step, s (default: the parameter file's).
    """

    kind: str
    parameters: params.ParameterSet
    method: str = "rk4"
    dt: float | None = None
    x: np.ndarray = field(init=False)
    u: np.ndarray = field(init=False)
    saturated: int = field(default=0, init=False)
    rejected: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.method not in integrators.METHODS:
            raise ValueError(f"integrator {self.method!r} is not one of {', '.join(integrators.METHODS)}")
        p = self.parameters.values
        self._model = KINDS[self.kind][2]
        self._c = KINDS[self.kind][1](p)
        self._method = integrators.METHODS[self.method]
        self.dt = float(self.dt or p.dt)
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError("dt must be a positive number of seconds")
        self.fields = KINDS[self.kind][3]
        self.low, self.high = command_limits(self.kind, p)
        self.x = np.zeros(14)
        self.u = np.zeros(2)

    # -- state ---------------------------------------------------------------------------
    def set_state(self, **values: float) -> None:
        """Set state components by name (``x``, ``psi``, ``u``, ... and command fields)."""
        for name, value in values.items():
            if name in STATE_NAMES:
                self.x[STATE_NAMES.index(name)] = value
            elif name in self.fields:
                self.x[12 + self.fields.index(name)] = value
            else:
                raise KeyError(f"{self.kind} has no state {name!r}")

    def state(self) -> dict[str, float]:
        """Named state: eta, nu, and the actual actuator states (command field names)."""
        out = {n: float(v) for n, v in zip(STATE_NAMES, self.x[:12])}
        out.update({f: float(v) for f, v in zip(self.fields, self.x[12:14])})
        return out

    # -- commands ------------------------------------------------------------------------
    def command(self, values: dict[str, float]) -> bool:
        """Apply a command; returns True if any field was saturated.

        Raises
        ------
        CommandError
            If a field is missing, unknown, or not a finite number (the command is dropped).
        """
        if set(values) != set(self.fields):
            self.rejected += 1
            raise CommandError(f"{self.kind} takes {', '.join(self.fields)}; got {', '.join(sorted(values))}")
        u = np.array([values[f] for f in self.fields], dtype=float)
        if not np.isfinite(u).all():
            self.rejected += 1
            raise CommandError(f"command {values} is not finite")
        clipped = np.clip(u, self.low, self.high)
        hit = bool((clipped != u).any())
        self.saturated += hit
        self.u = clipped
        return hit

    def stop_actuators(self) -> None:
        """Failsafe: propellers stopped, rudder amidships."""
        self.u = np.zeros(2)

    # -- time ----------------------------------------------------------------------------
    def step(self, duration: float) -> None:
        """Integrate over ``duration`` seconds: whole steps ``dt``, then one shorter step for
        any remainder (so a control period need not be a multiple of the step)."""
        if not (duration >= 0 and math.isfinite(duration)):
            raise ValueError(f"duration {duration} s must be a finite number >= 0")
        steps = int(math.floor(duration / self.dt + 1e-9))
        rest = duration - steps * self.dt
        if steps:
            self.x = integrators.integrate(self._model, self._method, self.x, self.u, self._c, self.dt, steps)
        if rest > 1e-9 * self.dt:
            self.x = integrators.integrate(self._model, self._method, self.x, self.u, self._c, rest, 1)
