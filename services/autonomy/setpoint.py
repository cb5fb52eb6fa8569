"""Set-point mode, transport-free: outside speed and yaw-rate set-points -> actuators, no planner.

May touch: the control module and the PID (pure). The autonomy component feeds it the
vessel's state and the latest :class:`~shipsim.common.messages.SetPoint` (from a ROS 2
node's ``cmd_vel``, say) and publishes what it returns.

- Yaw rate: a PI(D) on the yaw-rate error ``r_d - r`` (rad/s) gives the heading
  controller's output in the actuator's unit (rad of rudder, or N m of yaw moment), then
  the same allocation as the paper's pilot (:mod:`.control`; for the Otter paper eq. (9)).
- Speed: shaft speed = ``cruise_shaft_speed * u_d / cruise_speed`` (feed-forward from the
  autonomy parameters' cruise point: the model's steady surge at that shaft speed)
  ``+ k_speed (u_d - u)``, within the shaft limits.
- A set-point older than ``timeout`` s (or none yet) stops the vessel (propellers at rest,
  rudder amidships): a controller that goes away never leaves a ship under way.

Parameters are per vessel kind in ``data/setpoint_<kind>.toml``.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from shipsim.common.paramfile import ParamsBase
from shipsim.common.paramfile import load as _load

from . import control
from .params import AutonomyParams
from .pid import HeadingPID

DATA = Path(__file__).parent / "data"


class SetpointParams(ParamsBase):
    """Set-point mode of one vessel kind."""

    k_speed: float = Field(ge=0)
    """Shaft speed per m/s of speed error, rad/s per m/s."""
    shaft_speed_min: float
    """Lowest shaft speed commanded, rad/s (0 for a ship that does not go astern here)."""
    kp_rate: float = Field(ge=0)
    """Yaw-rate gain: rad of rudder, or N m, per rad/s of yaw-rate error."""
    ki_rate: float = Field(ge=0)
    """Integral gain on the yaw-rate error, per rad."""
    integral_limit: float = Field(ge=0)
    """Largest integral contribution, same unit as the output."""
    timeout: float = Field(gt=0)
    """A set-point older than this stops the vessel, s."""


def load(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> SetpointParams:
    """Set-point parameters of a vessel kind (``data/setpoint_<kind>.toml`` unless ``path``)."""
    path = Path(path) if path else DATA / f"setpoint_{kind}.toml"
    return _load(kind, SetpointParams, path, overrides).values


class SetpointPilot:
    """One vessel in set-point mode.

    Parameters
    ----------
    params : AutonomyParams
        The vessel's autonomy parameters (actuation, output limit, cruise shaft speed and
        speed, allocation constants, shaft limits).
    sp : SetpointParams
        Its set-point parameters.
    """

    def __init__(self, params: AutonomyParams, sp: SetpointParams) -> None:
        self.p, self.sp = params, sp
        # A PI on the rate error: HeadingPID wraps its error to (-pi, pi], harmless for rates
        # far below pi rad/s; no derivative (a rate's derivative is the noisy acceleration).
        self.pid = HeadingPID(sp.kp_rate, sp.ki_rate, 0.0, params.output_limit, sp.integral_limit)
        self.last_t: float | None = None

    def step(
        self, t: float, u: float, r: float, speed: float | None, yaw_rate: float | None, age: float
    ) -> dict[str, float]:
        """Actuator command at time ``t`` (s) for surge ``u`` (m/s), yaw rate ``r`` (rad/s,
        clockwise) and the set-points (m/s, rad/s clockwise) received ``age`` s ago (None:
        none yet)."""
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        if speed is None or yaw_rate is None or age > self.sp.timeout:
            self.pid.reset()
            return control.stopped(self.p)
        shaft = self.p.cruise_shaft_speed * speed / self.p.cruise_speed + self.sp.k_speed * (speed - u)
        shaft = max(self.sp.shaft_speed_min, min(self.p.shaft_speed_max, shaft))
        out = self.pid.update(yaw_rate - r, dt)
        if self.p.actuation == "rudder":
            return control.rudder_command(out, self.p, shaft)
        return control.differential_command(out, self.p, shaft)
