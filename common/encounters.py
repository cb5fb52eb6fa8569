"""Encounters between an own ship and a target ship from their tracks: CPA, relative track,
and the encounter type at first detection (COLREG rules 13-15).

May touch: numpy, the parameter file ``data/colreg.toml`` (read). Pure: tracks in, numbers
out; no transport.

Frames as the contract has them: NED, x north, y east, heading psi from north, clockwise
(to starboard). Relative bearings are from the vessel's bow, clockwise (starboard positive),
in (-180, 180] degrees.

Encounter types, judged once, at first detection (when the target enters the detection
range: the AIS range when there is one, else the LiDAR's), from the geometry of rules 13-15
(COLREG 1972) and the entry criteria of Woerner et al. 2018:

- ``none``: no risk of collision: the straight-line prediction at detection opens or passes
  farther than ``risk_cpa_lengths`` (Woerner's preferred passing range r_pref);
- ``overtaking``: own ship comes up from more than 22.5 deg abaft the target's beam (rule 13);
- ``overtaken``: the target comes up so on the own ship (own ship stands on, rule 17);
- ``head_on``: target within ``head_on_bearing_deg`` of own bow on a reciprocal course
  within ``head_on_course_deg`` (rule 14);
- ``crossing_give_way``: crossing with the target on own starboard side (rule 15, 16);
- ``crossing_stand_on``: crossing with the target on own port side (rule 17).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

#: The parameter file of the classification and scores.
PARAMS_FILE = Path(__file__).parent / "data" / "colreg.toml"

#: The encounter types, in the order tables list them.
TYPES = ("head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken", "none")


class ColregParams(BaseModel):
    """The values of ``data/colreg.toml`` (see the file for units, meaning and sources)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    reference_length_m: float = Field(gt=0)
    r_min_lengths: float = Field(gt=0)
    r_nm_lengths: float = Field(gt=0)
    r_col_lengths: float = Field(ge=0)
    gamma_nm: float = Field(ge=0, le=1)
    gamma_col: float = Field(ge=0, le=1)
    risk_cpa_lengths: float = Field(gt=0)
    stage3_lengths: float = Field(gt=0)
    stage4_lengths: float = Field(ge=0)
    head_on_bearing_deg: float = Field(gt=0, lt=90)
    head_on_course_deg: float = Field(gt=0, lt=90)
    abaft_beam_deg: float = Field(gt=90, lt=180)
    manoeuvre_course_deg: float = Field(gt=0)
    manoeuvre_speed_fraction: float = Field(gt=0)
    apparent_course_deg: float = Field(gt=0)
    apparent_speed_fraction: float = Field(gt=0)
    non_apparent_max: float = Field(ge=0, le=1)
    starboard_turn_deg: float = Field(gt=0)
    gamma_nsb_14: float = Field(ge=0)
    gamma_delay_14: float = Field(ge=0)
    gamma_bearing_14: float = Field(ge=0)
    gamma_ahead_15: float = Field(ge=0)
    gamma_ahead_13: float = Field(ge=0)
    ahead_13_deg: float = Field(gt=0, lt=180)
    gamma_17_safety: float = Field(ge=0)
    gamma_17_port: float = Field(ge=0)


def load_params(path: Path | str = PARAMS_FILE) -> ColregParams:
    """The classification and score parameters (``data/colreg.toml``).

    Raises
    ------
    ValueError
        For a file that is not valid (the message names the file and the problem).
    """
    path = Path(path)
    doc = tomllib.loads(path.read_text())
    if not doc.get("source"):
        raise ValueError(f"{path}: a [source] table is required")
    p = ColregParams.model_validate(doc.get("parameters", {}))
    if not p.r_min_lengths > p.r_nm_lengths > p.r_col_lengths:
        raise ValueError(f"{path}: need r_min_lengths > r_nm_lengths > r_col_lengths")
    if not p.stage3_lengths > p.stage4_lengths:
        raise ValueError(f"{path}: need stage3_lengths > stage4_lengths")
    return p


@dataclass
class Track:
    """One vessel's track, sampled at increasing times.

    Attributes
    ----------
    vessel_id : str
    t : ndarray
        Times, s (strictly increasing).
    x, y : ndarray
        North and east position, m.
    psi : ndarray
        Heading from north, clockwise, rad.
    vn, ve : ndarray
        Velocity over ground, north and east, m/s.
    length : float
        Hull length, m.
    """

    vessel_id: str
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vn: np.ndarray
    ve: np.ndarray
    length: float

    @classmethod
    def from_body(cls, vessel_id, t, x, y, psi, u, v, length) -> Track:
        """A track from body-frame surge ``u`` and sway ``v`` (to starboard), m/s."""
        t, x, y, psi, u, v = (np.asarray(a, dtype=float) for a in (t, x, y, psi, u, v))
        c, s = np.cos(psi), np.sin(psi)
        return cls(vessel_id, t, x, y, psi, u * c - v * s, u * s + v * c, float(length))

    @property
    def speed(self) -> np.ndarray:
        """Speed over ground, m/s."""
        return np.hypot(self.vn, self.ve)

    def at(self, t: np.ndarray) -> Track:
        """This track linearly interpolated at times ``t`` (inside its own time span)."""
        psi = np.interp(t, self.t, np.unwrap(self.psi))
        return Track(
            self.vessel_id,
            np.asarray(t, dtype=float),
            np.interp(t, self.t, self.x),
            np.interp(t, self.t, self.y),
            psi,
            np.interp(t, self.t, self.vn),
            np.interp(t, self.t, self.ve),
            self.length,
        )


def wrap_deg(a):
    """Angle(s) wrapped to (-180, 180] degrees."""
    a = np.asarray(a, dtype=float)
    w = np.mod(a + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)


def relative_bearing_deg(x, y, psi, tx, ty):
    """Bearing of the point (``tx``, ``ty``) from a vessel at (``x``, ``y``) heading ``psi``
    (rad), from its bow, clockwise, degrees in (-180, 180]."""
    return wrap_deg(np.degrees(np.arctan2(np.asarray(ty) - y, np.asarray(tx) - x) - psi))


@dataclass
class Pair:
    """An own ship and a target on common times (the own ship's, where both have states)."""

    own: Track
    target: Track

    @classmethod
    def of(cls, own: Track, target: Track) -> Pair | None:
        """The pair on the own ship's times inside the target's time span (None: no overlap)."""
        keep = (own.t >= target.t[0]) & (own.t <= target.t[-1])
        if keep.sum() < 2:
            return None
        o = Track(own.vessel_id, *(a[keep] for a in (own.t, own.x, own.y, own.psi, own.vn, own.ve)), own.length)
        return cls(o, target.at(o.t))

    @property
    def dx(self) -> np.ndarray:
        """Relative position of the target, north, m."""
        return self.target.x - self.own.x

    @property
    def dy(self) -> np.ndarray:
        """Relative position of the target, east, m."""
        return self.target.y - self.own.y

    @property
    def range(self) -> np.ndarray:
        """Centre-to-centre range, m."""
        return np.hypot(self.dx, self.dy)

    def bearing_deg(self) -> np.ndarray:
        """Relative bearing of the target from the own ship's bow (beta), deg."""
        o = self.own
        return relative_bearing_deg(o.x, o.y, o.psi, self.target.x, self.target.y)

    def aspect_deg(self) -> np.ndarray:
        """Relative bearing of the own ship from the target's bow (alpha), deg."""
        t = self.target
        return relative_bearing_deg(t.x, t.y, t.psi, self.own.x, self.own.y)


def cpa(pair: Pair) -> tuple[float, float, int]:
    """The closest point of approach along the tracks: (range m, time s, sample index)."""
    r = pair.range
    i = int(np.argmin(r))
    return float(r[i]), float(pair.own.t[i]), i


def predicted_cpa(dx: float, dy: float, dvn: float, dve: float) -> tuple[float, float]:
    """Straight-line CPA of a target at relative position (``dx``, ``dy``) m moving at
    relative velocity (``dvn``, ``dve``) m/s: (distance m, time to it s; 0 if opening)."""
    v2 = dvn * dvn + dve * dve
    tcpa = 0.0 if v2 < 1e-12 else max(0.0, -(dx * dvn + dy * dve) / v2)
    return math.hypot(dx + dvn * tcpa, dy + dve * tcpa), tcpa


def detection_index(pair: Pair, detect_range: float) -> int | None:
    """First sample at which the target is within ``detect_range`` m (None: never)."""
    inside = np.nonzero(pair.range <= detect_range)[0]
    return int(inside[0]) if len(inside) else None


def classify(pair: Pair, i: int, params: ColregParams) -> str:
    """The encounter type at sample ``i`` from the rule 13-15 geometry (see the module)."""
    o, t = pair.own, pair.target
    dx, dy = float(pair.dx[i]), float(pair.dy[i])
    dcpa, tcpa = predicted_cpa(dx, dy, float(t.vn[i] - o.vn[i]), float(t.ve[i] - o.ve[i]))
    if tcpa <= 0.0 or dcpa >= params.risk_cpa_lengths * o.length:
        return "none"
    beta = float(pair.bearing_deg()[i])  # target from own bow
    alpha = float(pair.aspect_deg()[i])  # own ship from the target's bow
    if abs(alpha) > params.abaft_beam_deg:  # rule 13: own ship comes up from abaft the target's beam
        return "overtaking"
    if abs(beta) > params.abaft_beam_deg:
        return "overtaken"
    reciprocal = abs(float(wrap_deg(math.degrees(t.psi[i] - o.psi[i]) - 180.0)))
    if abs(beta) <= params.head_on_bearing_deg and reciprocal <= params.head_on_course_deg:
        return "head_on"
    return "crossing_give_way" if beta > 0 else "crossing_stand_on"


@dataclass
class Encounter:
    """One own ship against one target.

    Attributes
    ----------
    own_id, target_id : str
    type : str
        One of :data:`TYPES` (``none`` also when the target is never detected).
    detected_at : float or None
        Time of first detection, s.
    detect_range_m : float
        The detection range used, m.
    cpa_m : float
        Centre-to-centre range at CPA, m.
    cpa_time_s : float
        Time of CPA, s.
    i_detect, i_cpa : int or None
        Sample indices (of :attr:`pair`) of detection and CPA.
    pair : Pair
        The tracks on common times.
    """

    own_id: str
    target_id: str
    type: str
    detected_at: float | None
    detect_range_m: float
    cpa_m: float
    cpa_time_s: float
    i_detect: int | None
    i_cpa: int
    pair: Pair = field(repr=False)


def encounter(own: Track, target: Track, detect_range: float, params: ColregParams) -> Encounter | None:
    """The encounter of ``own`` with ``target`` (None: their tracks do not overlap in time).

    The type is judged at first detection; the CPA is the closest range along the tracks
    (after detection when detected, since manoeuvres are judged from there on).
    """
    pair = Pair.of(own, target)
    if pair is None:
        return None
    i_det = detection_index(pair, detect_range)
    kind = "none" if i_det is None else classify(pair, i_det, params)
    r, t_cpa, i_cpa = cpa(pair)
    return Encounter(
        own.vessel_id,
        target.vessel_id,
        kind,
        None if i_det is None else float(pair.own.t[i_det]),
        float(detect_range),
        r,
        t_cpa,
        i_det,
        i_cpa,
        pair,
    )
