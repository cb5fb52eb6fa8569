"""COLREG scores of encounters after Woerner et al. (2016, 2018) and Minne (2017).

May touch: numpy, :mod:`.encounters`. Pure: encounters in, scores out; no transport.

Every score is in [0, 1] (1: the rules kept, safely). With the own ship's length L, its
ranges are r_min, r_nm, r_col = ``*_lengths`` x L (``data/colreg.toml``, sources there). From
first detection (range r_det, heading psi_0, speed u_0) to CPA (range r_cpa):

- manoeuvre onset: the first sample whose heading differs from psi_0 by
  ``manoeuvre_course_deg`` or whose speed differs from u_0 by ``manoeuvre_speed_fraction`` x
  u_0; r_man is the range there (none: r_man = r_cpa);
- course changes dchi_stbd, dchi_port: the largest heading change from psi_0 to starboard
  and to port; dchi = the larger; du: the largest speed change from u_0;
- safety S (Minne): 1 at r_cpa >= r_min; 1 - gamma_nm (r_min - r)/(r_min - r_nm) down to
  r_nm; 1 - gamma_nm - gamma_col (r_nm - r)/(r_nm - r_col) down to r_col; 0 inside r_col;
- delay penalty (Minne): P_delay = clip((r_det - r_man)/(r_det - r_cpa), 0, 1);
- non-apparent penalty (Minne, stricter than Woerner's alg. 14):
  P_na_chi = R_max max(0, 1 - dchi^2 / dchi_app^2), P_na_u likewise with du / (f_app u_0);
  rule 8(b) asks a change of course and/or speed that is readily apparent, so
  P_na = min(P_na_chi, P_na_u);
- rule 8 (early, apparent action): S_8 = (1 - P_delay)(1 - P_na); give-way (rule 16):
  S_16 = S x S_8;
- head-on (rule 14, Woerner alg. 8 as Minne): P_nsb = 1 for a net port turn, else
  (1 - min(1, dchi_stbd / phi_sb))^2 (no starboard turn: 1; phi_sb or more: 0);
  port-to-port at CPA from the bearings beta (target from own bow) and alpha (own ship
  from the target's bow): S_ptp = ((1 - sin beta)/2)^2 ((1 - sin alpha)/2)^2 (1 when each
  sees the other abeam to port), P_sts = 1 - S_ptp;
  S_14 = S (1 - P_na_chi)(1 - gamma_nsb P_nsb - gamma_delay P_delay - gamma_bearing P_sts);
- crossing give-way (rule 15): S_15 = S_16 - gamma_ahead_15 P_ahead, P_ahead = 1 if the own
  ship crossed the target's heading line ahead of it before CPA;
- overtaking (rule 13): S_13 = S_16 - gamma_ahead_13 P_ahead13, P_ahead13 = 1 if at CPA the
  own ship is within ``ahead_13_deg`` of the target's bow;
- stand-on (rule 17, crossing stand-on and overtaken; after Minne): the stand-on vessel
  keeps course and speed until the give-way vessel fails to act: a manoeuvre started beyond
  the stage-3 range counts fully, inside stage 4 not at all:
  P_when = clip((r_man - r_stage4)/(r_stage3 - r_stage4), 0, 1) (0 without a manoeuvre),
  P_chi = min(1, dchi / dchi_app), P_u = min(1, du / (f_app u_0)), P_port = 1 for a port
  turn in a crossing (rule 17(c));
  S_17 = 1 - gamma_17_safety (1 - S) - P_when (P_chi + P_u) - gamma_17_port P_port;
- no applicable rule (``none``): S alone.

An encounter's score is the one of its type (clipped to [0, 1]); a run's ``colreg_score``
is their mean over the targets that were detected (a target never within the detection
range is no encounter: its CPA still counts in ``cpa_min_m``). What differs from the
sources is said in docs/autonomy/scores.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .encounters import ColregParams, Encounter, Track, encounter, load_params, wrap_deg


def _clip01(v: float) -> float:
    return float(min(1.0, max(0.0, v)))


def ranges(length: float, params: ColregParams) -> tuple[float, float, float]:
    """(r_min, r_nm, r_col) of an own ship of hull length ``length`` m, m."""
    return params.r_min_lengths * length, params.r_nm_lengths * length, params.r_col_lengths * length


def safety(r_cpa: float, length: float, params: ColregParams) -> float:
    """Minne's safety score of the range at CPA ``r_cpa`` m for an own ship of ``length`` m."""
    r_min, r_nm, r_col = ranges(length, params)
    if r_cpa >= r_min:
        return 1.0
    if r_cpa >= r_nm:
        return 1.0 - params.gamma_nm * (r_min - r_cpa) / (r_min - r_nm)
    if r_cpa >= r_col:
        return _clip01(1.0 - params.gamma_nm - params.gamma_col * (r_nm - r_cpa) / (r_nm - r_col))
    return 0.0


@dataclass
class Manoeuvre:
    """What the own ship did from detection to CPA."""

    onset_s: float | None
    """Time of the manoeuvre's onset, s (None: none)."""
    range_at_onset_m: float
    """Range to the target at the onset (none: at CPA), m."""
    starboard_deg: float
    """Largest heading change to starboard from the heading at detection, deg."""
    port_deg: float
    """Largest heading change to port, deg."""
    speed_change: float
    """Largest speed change from the speed at detection, m/s."""
    speed0: float
    """Speed at detection, m/s."""


def manoeuvre(enc: Encounter, params: ColregParams) -> Manoeuvre:
    """The own ship's manoeuvre in ``enc`` (between detection and CPA)."""
    p, i0, i1 = enc.pair, enc.i_detect, enc.i_cpa
    o = p.own
    dpsi = np.degrees(np.unwrap(o.psi[i0 : i1 + 1]) - np.unwrap(o.psi[i0 : i1 + 1])[0])
    speed = o.speed[i0 : i1 + 1]
    u0 = float(speed[0])
    du = np.abs(speed - u0)
    moved = (np.abs(dpsi) >= params.manoeuvre_course_deg) | (du >= params.manoeuvre_speed_fraction * max(u0, 1e-9))
    k = np.nonzero(moved)[0]
    r = p.range
    return Manoeuvre(
        onset_s=float(o.t[i0 + k[0]]) if len(k) else None,
        range_at_onset_m=float(r[i0 + k[0]]) if len(k) else float(r[i1]),
        starboard_deg=float(max(0.0, dpsi.max())),
        port_deg=float(max(0.0, -dpsi.min())),
        speed_change=float(du.max()),
        speed0=u0,
    )


def crossed_ahead(enc: Encounter) -> bool:
    """Whether the own ship crossed the target's heading line ahead of the target between
    detection and CPA (the target's frame: the own ship's lateral offset changes sign while
    it is forward of the target)."""
    p, i0, i1 = enc.pair, enc.i_detect, enc.i_cpa
    t = p.target
    c, s = np.cos(t.psi[i0 : i1 + 1]), np.sin(t.psi[i0 : i1 + 1])
    dx, dy = -p.dx[i0 : i1 + 1], -p.dy[i0 : i1 + 1]  # own ship relative to the target
    ahead = dx * c + dy * s
    lateral = -dx * s + dy * c
    flips = np.nonzero(np.sign(lateral[1:]) != np.sign(lateral[:-1]))[0]
    return bool(np.any(ahead[flips] > 0.0) or np.any(ahead[flips + 1] > 0.0))


@dataclass
class Score:
    """The scores of one encounter (see the module for the formulas); ``None``: not applicable."""

    score: float
    safety: float
    rule8: float | None
    rule: str | None
    """The rule whose score is :attr:`score` (``"13"``, ``"14"``, ``"15"``, ``"17"``; None: safety only)."""
    penalties: dict
    manoeuvre: Manoeuvre | None


def score(enc: Encounter, params: ColregParams) -> Score:
    """The scores of ``enc`` for its own ship (its length from the own ship's track)."""
    length = enc.pair.own.length
    s = safety(enc.cpa_m, length, params)
    if enc.type == "none" or enc.i_detect is None:
        return Score(s, s, None, None, {}, None)
    m = manoeuvre(enc, params)
    r_det = float(enc.pair.range[enc.i_detect])
    span = r_det - enc.cpa_m
    p_delay = _clip01((r_det - m.range_at_onset_m) / span) if span > 1e-9 else 0.0
    dchi = max(m.starboard_deg, m.port_deg)
    u_app = params.apparent_speed_fraction * max(m.speed0, 1e-9)
    p_na_chi = params.non_apparent_max * max(0.0, 1.0 - dchi**2 / params.apparent_course_deg**2)
    p_na_u = params.non_apparent_max * max(0.0, 1.0 - (m.speed_change / u_app) ** 2)
    p_na = min(p_na_chi, p_na_u)
    s8 = (1.0 - p_delay) * (1.0 - p_na)
    s16 = s * s8
    pen = {"delay": round(p_delay, 4), "non_apparent": round(p_na, 4)}
    if enc.type == "head_on":
        if m.port_deg > m.starboard_deg and m.port_deg >= params.manoeuvre_course_deg:
            p_nsb = 1.0
        else:
            p_nsb = (1.0 - min(1.0, m.starboard_deg / params.starboard_turn_deg)) ** 2
        i = enc.i_cpa
        beta = math.radians(float(enc.pair.bearing_deg()[i]))
        alpha = math.radians(float(enc.pair.aspect_deg()[i]))
        p_sts = 1.0 - ((1.0 - math.sin(beta)) / 2.0) ** 2 * ((1.0 - math.sin(alpha)) / 2.0) ** 2
        value = (
            s
            * (1.0 - p_na_chi)
            * (1.0 - params.gamma_nsb_14 * p_nsb - params.gamma_delay_14 * p_delay - params.gamma_bearing_14 * p_sts)
        )
        pen.update(non_starboard=round(p_nsb, 4), starboard_to_starboard=round(p_sts, 4))
        rule = "14"
    elif enc.type == "crossing_give_way":
        p_ahead = 1.0 if crossed_ahead(enc) else 0.0
        value = s16 - params.gamma_ahead_15 * p_ahead
        pen["ahead"] = p_ahead
        rule = "15"
    elif enc.type == "overtaking":
        aspect = abs(float(enc.pair.aspect_deg()[enc.i_cpa]))
        p_ahead = 1.0 if aspect < params.ahead_13_deg else 0.0
        value = s16 - params.gamma_ahead_13 * p_ahead
        pen["ahead"] = p_ahead
        rule = "13"
    else:  # crossing_stand_on, overtaken: rule 17
        r3, r4 = params.stage3_lengths * length, params.stage4_lengths * length
        p_when = _clip01((m.range_at_onset_m - r4) / (r3 - r4)) if m.onset_s is not None else 0.0
        p_chi = min(1.0, dchi / params.apparent_course_deg)
        p_u = min(1.0, m.speed_change / u_app)
        port = enc.type == "crossing_stand_on" and m.port_deg > m.starboard_deg
        p_port = 1.0 if port and m.port_deg >= params.manoeuvre_course_deg else 0.0
        value = 1.0 - params.gamma_17_safety * (1.0 - s) - p_when * (p_chi + p_u) - params.gamma_17_port * p_port
        pen = {"early": round(p_when, 4), "course": round(p_chi, 4), "speed": round(p_u, 4), "port_turn": p_port}
        rule = "17"
        s8 = None  # rule 8's early action is the give-way vessel's duty
    return Score(_clip01(value), s, None if s8 is None else _clip01(s8), rule, pen, m)


def evaluate(
    tracks: dict[str, Track],
    own_ids,
    detect_range: dict[str, float] | float,
    params: ColregParams | None = None,
) -> list[tuple[Encounter, Score]]:
    """Every encounter of each own ship with every other vessel, scored.

    Parameters
    ----------
    tracks : dict of str to Track
        Every vessel's track.
    own_ids : iterable of str
        The own ships (the autonomous vessels of a run).
    detect_range : float or dict of str to float
        Detection range, m (per own ship, or one for all): the AIS range, else the LiDAR's.
    params : ColregParams, optional
        Default: ``data/colreg.toml``.
    """
    params = params or load_params()
    out = []
    for own_id in own_ids:
        rng = detect_range[own_id] if isinstance(detect_range, dict) else detect_range
        for tid in sorted(tracks):
            if tid == own_id:
                continue
            enc = encounter(tracks[own_id], tracks[tid], rng, params)
            if enc is not None:
                out.append((enc, score(enc, params)))
    return out


def summary_fields(results: list[tuple[Encounter, Score]], params: ColregParams | None = None) -> dict:
    """The summary fields of a run's encounters: ``cpa_min_m`` (over every pair), ``r_min_m``
    (the smallest own ship's r_min), ``colreg_score`` (the mean over the pairs whose target was
    detected; None if none was), ``encounter_types`` (``own>target:type``, comma-separated) and
    ``encounters`` (one dict each, the manoeuvre's onset, its lead before CPA, s, and the range
    there, m); every field None without a pair."""
    params = params or load_params()
    if not results:
        return {"cpa_min_m": None, "r_min_m": None, "colreg_score": None, "encounter_types": None, "encounters": None}
    rows = []
    for enc, sc in results:
        r_min, r_nm, r_col = ranges(enc.pair.own.length, params)
        m = sc.manoeuvre
        rows.append(
            {
                "own": enc.own_id,
                "target": enc.target_id,
                "type": enc.type,
                "detected_at_s": None if enc.detected_at is None else round(enc.detected_at, 3),
                "detect_range_m": round(enc.detect_range_m, 3),
                "cpa_m": round(enc.cpa_m, 3),
                "cpa_time_s": round(enc.cpa_time_s, 3),
                "r_min_m": round(r_min, 3),
                "r_nm_m": round(r_nm, 3),
                "r_col_m": round(r_col, 3),
                "score": round(sc.score, 4),
                "safety": round(sc.safety, 4),
                "rule8": None if sc.rule8 is None else round(sc.rule8, 4),
                "rule": sc.rule,
                "penalties": sc.penalties,
                "manoeuvre_onset_s": None if m is None or m.onset_s is None else round(m.onset_s, 3),
                "manoeuvre_lead_s": None if m is None or m.onset_s is None else round(enc.cpa_time_s - m.onset_s, 3),
                "range_at_manoeuvre_m": None if m is None or m.onset_s is None else round(m.range_at_onset_m, 3),
                "starboard_deg": None if m is None else round(m.starboard_deg, 2),
                "port_deg": None if m is None else round(m.port_deg, 2),
            }
        )
    detected = [s.score for e, s in results if e.detected_at is not None]
    return {
        "cpa_min_m": round(min(e.cpa_m for e, _ in results), 3),
        "r_min_m": round(min(ranges(e.pair.own.length, params)[0] for e, _ in results), 3),
        "colreg_score": round(float(np.mean(detected)), 4) if detected else None,
        "encounter_types": ",".join(f"{e.own_id}>{e.target_id}:{e.type}" for e, _ in results),
        "encounters": rows,
    }


__all__ = ["Score", "Manoeuvre", "evaluate", "score", "safety", "ranges", "summary_fields", "wrap_deg"]
