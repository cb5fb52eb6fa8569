"""Parameters of the ``colreg`` planner per vessel kind (:mod:`.planners.colreg`): TOML files
``data/colreg_<kind>.toml``, format :mod:`shipsim.common.paramfile`.

May touch: the parameter files (read).
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from shipsim.common.paramfile import ParamsBase, ParamsError

from .params import load_planner


__all__ = ["ColregPlannerParams", "ParamsError", "load_colreg"]


class ColregPlannerParams(ParamsBase):
    """Scenario-based MPC (Johansen, Perez and Cristofaro 2016) of one vessel kind. Distances in
    own-ship lengths L, times in s unless said."""

    course_offsets_deg: list[float] = Field(min_length=2)
    """The candidate course offsets from the bearing to the active waypoint, deg (starboard
    positive); 0 must be one of them."""
    speed_factors: list[float] = Field(min_length=1)
    """The candidate speed factors P: shaft speed as a fraction of the cruise shaft speed
    (about the speed's fraction); 1 must be one of them."""
    return_after_lengths: list[float] = Field(default_factory=list)
    """Return times of the two-segment candidates (:mod:`.planners.branching`) as the time to
    run this many own lengths at cruise speed, L (each > 0; empty: held candidates only)."""
    k_speed: float = Field(ge=0)
    """Cost of a speed factor P: k_P (1 - P) (Johansen's f)."""
    k_dspeed: float = Field(ge=0)
    """Hysteresis: cost of a change of the speed factor, per unit (Johansen's g)."""
    horizon_lengths: float = Field(gt=0)
    """Prediction horizon T as the time to run this many own lengths at cruise speed, L."""
    reach_floor_lengths: float = Field(gt=0)
    """The prediction runs at least the time to cover this many own lengths at cruise speed, L,
    though the active waypoint be nearer (it ends there otherwise: the run ends at the goal),
    so that near the goal a target still closing is seen."""
    prediction_step: float = Field(gt=0)
    """Time step of the prediction, s."""
    turn_rate: float = Field(gt=0)
    """Rate of turn assumed in the prediction of the own ship's candidate courses, rad/s."""
    d_safe_lengths: float = Field(gt=0)
    """Safety distance d_safe of the collision risk (Johansen eq. 6), L: a predicted distance
    below it is a risk."""
    inside_factor: float = Field(gt=0, le=1)
    """A target first seen nearer than d_safe gets this fraction of its range then as its
    safety distance (it cannot be kept farther than it already is)."""
    p_time: float = Field(ge=0)
    """Exponent p of the time discount (T / t)^p of the collision risk (Johansen eq. 6)."""
    q_distance: float = Field(ge=1)
    """Exponent q of the distance factor (d_safe / d)^q of the collision risk (Johansen eq. 6)."""
    k_coll: float = Field(gt=0)
    """Collision cost factor K_coll of C = K_coll |v_own - v_target|^2 (Johansen eq. 7), with
    velocities in units of the own cruise speed."""
    relative_speed_floor: float = Field(ge=0)
    """Least relative speed in C, in units of the own cruise speed (an overtaking target, whose
    relative speed is small, still costs)."""
    kappa_port: float = Field(ge=0)
    """COLREG cost kappa of a port turn toward a head-on target, a target to be given way to,
    or a crossing target on the port side (rules 14, 15, 17(c))."""
    kappa_ahead: float = Field(ge=0)
    """COLREG cost of crossing ahead of a target to be given way to (rule 15)."""
    kappa_stand_on: float = Field(ge=0)
    """COLREG cost of any course change as the stand-on vessel before it may act (rule 17 a(i))."""
    stand_on_risk_when_moved: bool = False
    """The risk of a target the own ship stands on for is waived only for the candidate that
    keeps course and speed (true), or for every candidate (false, the measured default): with
    true a manoeuvre made for another target counts its risk to the stand-on target (ours)."""
    stand_on_act_lengths: float = Field(gt=0)
    """The stand-on vessel may act (rule 17 a(ii)) once the give-way vessel is nearer than
    this and its straight-line CPA is still below d_safe, L."""
    k_chi_starboard: float = Field(ge=0)
    """Cost of a starboard offset of 90 deg (quadratic in the offset; Johansen's f)."""
    k_chi_port: float = Field(ge=0)
    """Cost of a port offset of 90 deg (quadratic; higher than to starboard: the preference)."""
    k_dchi_starboard: float = Field(ge=0)
    """Hysteresis: cost of changing the offset by 90 deg to starboard of the last (linear; Johansen's g)."""
    k_dchi_port: float = Field(ge=0)
    """Hysteresis: cost of changing the offset by 90 deg to port of the last (linear)."""
    clear_lengths: float = Field(gt=0)
    """A target farther than this and opening is clear: its encounter ends, L."""
    decision_period: float = Field(gt=0)
    """The offset is chosen again at this interval, s (the local layer runs every step)."""

    @model_validator(mode="after")
    def _offsets(self) -> ColregPlannerParams:
        if 0.0 not in self.course_offsets_deg:
            raise ValueError("course_offsets_deg must include 0 (keep the course to the waypoint)")
        if 1.0 not in self.speed_factors or any(not 0 <= f <= 1 for f in self.speed_factors):
            raise ValueError("speed_factors must include 1 (cruise) and lie within [0, 1]")
        if any(not r > 0 for r in self.return_after_lengths):
            raise ValueError("return_after_lengths must all be > 0")
        if any(abs(o) > 180 for o in self.course_offsets_deg):
            raise ValueError("course_offsets_deg must lie within +-180 deg")
        return self


def load_colreg(kind: str, path: str | Path | None = None, overrides: dict | None = None) -> ColregPlannerParams:
    """Parameters of the ``colreg`` planner for a vessel kind (``data/colreg_<kind>.toml`` unless ``path``).

    Raises
    ------
    ParamsError
        If the file or an override is unusable, or the kind has none.
    """
    return load_planner("colreg", ColregPlannerParams, kind, path, overrides)
