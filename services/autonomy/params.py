"""Autonomy parameters per vessel (the paper tuned them per vessel): TOML files in ``data/``
(format: :mod:`shipsim.common.paramfile`).

May touch: the parameter files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field

from shipsim.common.paramfile import ParamsBase, ParamsError
from shipsim.common.paramfile import load as _load

__all__ = ["AutonomyParams", "DATA", "ParamsError", "load"]

DATA = Path(__file__).parent / "data"


class AutonomyParams(ParamsBase):
    """Planner, heading controller and speed settings of one vessel kind."""

    planner: str = "paper"
    """Planner name (see ``shipsim.services.autonomy.planners``)."""
    r_avoid: float = Field(gt=0)
    """Avoidance distance r_avoid: rays shorter than this are obstacle, m (paper eqs. 12-13)."""
    half_beam: float = Field(gt=0)
    """Half the ship's beam for the extra danger zones, m."""
    margin: float = Field(ge=0)
    """Extra clearance added to the half beam in the danger zones, m."""
    actuation: Literal["rudder", "differential"]
    """rudder: the PID gives the rudder angle (ONRT); differential: it gives a yaw moment
    allocated to two propellers by paper eq. (9) (Otter)."""
    kp: float = Field(ge=0)
    """Proportional gain: rad of rudder, or N m, per rad of heading error."""
    ki: float = Field(ge=0)
    """Integral gain, per rad s."""
    kd: float = Field(ge=0)
    """Derivative gain, per rad/s."""
    output_limit: float = Field(gt=0)
    """PID output limit: rad of rudder, or N m of yaw moment."""
    integral_limit: float = Field(ge=0)
    """Largest integral contribution, same unit as the output."""
    cruise_shaft_speed: float = Field(gt=0)
    """Shaft speed while under way, rad/s (ONRT: 538 rpm = 56.34; Otter: each propeller's base)."""
    cruise_speed: float = Field(gt=0)
    """Nominal speed: the steady straight-ahead surge speed at ``cruise_shaft_speed``, m/s
    (the benchmark's optimal time OT = shortest path / this; checked against the dynamics
    model in tests/test_params.py)."""
    steerage_shaft_speed: float = Field(gt=0)
    """Shaft speed for minimum steerage while the scan is stale, rad/s."""
    thrust_k_pos: float = Field(default=0.01108, gt=0)
    """differential: thrust coefficient ahead per propeller, N/(rad/s)^2 (paper eq. 9 k_1 = k_2)."""
    thrust_k_neg: float = Field(default=0.006445, gt=0)
    """differential: thrust coefficient astern per propeller, N/(rad/s)^2."""
    propeller_y: float = Field(default=0.395, gt=0)
    """differential: lever arm of each propeller, m (l_1 = -y, l_2 = +y)."""
    shaft_speed_min: float = Field(default=-101.7)
    """differential: lowest shaft speed commanded, rad/s."""
    shaft_speed_max: float = Field(default=103.9)
    """Highest shaft speed commanded, rad/s."""
    stale_scan_periods: float = Field(default=3.0, gt=0)
    """A scan older than this many LiDAR periods is stale: hold psi_d at steerage speed."""
    stale_stop_periods: float = Field(default=10.0, gt=0)
    """A scan stale for this many periods stops the vessel."""


def load(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> AutonomyParams:
    """Parameters of a vessel kind (``data/paper_<kind>.toml`` unless ``path``)."""
    path = Path(path) if path else DATA / f"paper_{kind}.toml"
    return _load(kind, AutonomyParams, path, overrides).values
