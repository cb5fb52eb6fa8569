"""A simulated vessel: a model, its parameters, its state, and saturated commands.

May touch: the vessel registry (:mod:`shipsim.common.vessels`), the model modules it names,
the integrator, the parameter files. No Zenoh, no clock.

:class:`Vessel` is what the dynamics service and ``shipsim maneuver`` drive: ``command()``
checks and saturates actuator commands (NaN/Inf rejected, out-of-range values clipped and
counted), ``step(duration)`` integrates with the model's fixed step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shipsim.common import vessels

from . import integrators, params
from .state import ACT, N_ACTUATORS, N_STATES
from .state import NAMES as STATE_NAMES


class CommandError(ValueError):
    """A command that cannot be applied (NaN, Inf, wrong fields)."""


def kind_of(kind: str) -> vessels.VesselKind:
    """The registry entry of ``kind`` (:class:`params.ParamsError` if there is none)."""
    try:
        return vessels.get(kind)
    except ValueError as exc:
        raise params.ParamsError(str(exc)) from None


def load_params(kind: str, path=None, overrides=None) -> params.ParameterSet:
    """Load the parameter file of ``kind`` (the registry's unless ``path``), with overrides."""
    return params.load(kind, kind_of(kind).model_module().Params, path, overrides)


def command_limits(kind: str, p) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) physical limits of each command field, rad and rad/s."""
    return kind_of(kind).model_module().command_limits(p)


@dataclass
class Vessel:
    """One vessel being simulated.

    Parameters
    ----------
    kind : str
        A registered vessel kind (:mod:`shipsim.common.vessels`): ``onrt``, ``otter``, ...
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
        entry = kind_of(self.kind)
        model = entry.model_module()
        self.model = model
        self._integrate = integrators.for_model(model)
        self._c = model.constants(p)
        self._method = integrators.METHODS[self.method]
        self.dt = float(self.dt or p.dt)
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ValueError("dt must be a positive number of seconds")
        self.fields = entry.fields
        self.actuator = entry.actuator
        self.low, self.high = model.command_limits(p)
        self.x = np.zeros(N_STATES)
        self.u = np.zeros(N_ACTUATORS)

    # -- state ---------------------------------------------------------------------------
    def set_state(self, **values: float) -> None:
        """Set state components by name (``x``, ``psi``, ``u``, ... and command fields)."""
        for name, value in values.items():
            if name in STATE_NAMES:
                self.x[STATE_NAMES.index(name)] = value
            elif name in self.fields:
                self.x[ACT + self.fields.index(name)] = value
            else:
                raise KeyError(f"{self.kind} has no state {name!r}")

    def state(self) -> dict[str, float]:
        """Named state: eta, nu, and the actual actuator states (command field names)."""
        values = self.x.tolist()  # Python floats, the same values
        out = dict(zip(STATE_NAMES, values[:ACT]))
        out.update(zip(self.fields, values[ACT:N_STATES]))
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
        self.u = np.zeros(N_ACTUATORS)

    # -- time ----------------------------------------------------------------------------
    def step(self, duration: float) -> None:
        """Integrate over ``duration`` seconds: whole steps ``dt``, then one shorter step for
        any remainder (so a control period need not be a multiple of the step)."""
        if not (duration >= 0 and math.isfinite(duration)):
            raise ValueError(f"duration {duration} s must be a finite number >= 0")
        steps = int(math.floor(duration / self.dt + 1e-9))
        rest = duration - steps * self.dt
        if steps:
            self.x = self._integrate(self._method, self.x, self.u, self._c, self.dt, steps)
        if rest > 1e-9 * self.dt:
            self.x = self._integrate(self._method, self.x, self.u, self._c, rest, 1)
