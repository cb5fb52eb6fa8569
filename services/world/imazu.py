"""Imazu's 22 encounter cases as scenarios, scaled to the own ship.

May touch: the case table ``data/imazu.toml`` (read), the COLREG parameters
``common/data/colreg.toml`` (read: the reference length), the vessel registry (hull lengths),
the autonomy's parameter files (read: the own ship's cruise speed), numpy (the seeded
variants), tomli_w. No Zenoh, no clock.

The table (Sawada et al. 2021, Table 4; sources and differences in the data file) puts the
own ship 6 NM south of the CPA point heading north and every target where it reaches that
point when the own ship does. A case becomes a scenario for an own ship of kind ``k`` with
length L and cruise speed V: the own ship starts at (0, 0) heading north at V, under way
(its shaft at the speed that holds V, like a target), the CPA point is the table's 6 NM
ahead on the COLREG scores' length scale (:func:`start_lengths`: 1 NM = 1852 m /
``reference_length_m`` L, 111.1 L; so r_min = 10 L means the same in both), the goal
``goal_beyond_factor`` start distances beyond it; a target's position scales by the same
factor and its speed is its table ratio times V
(Froude similarity, V / sqrt(g L) kept; for a target of another kind the same Froude number
on its own length). The ratio is the target's distance to the CPA point over the own ship's
(Imazu's convention: all arrive together). Targets are of the own ship's kind and ``keep`` course and speed.
"""

from __future__ import annotations

import math
import re
import tomllib
from functools import cache
from pathlib import Path

import numpy as np
import tomli_w

from shipsim.common import encounters, vessels

DATA = Path(__file__).parent / "data" / "imazu.toml"
_NAME = re.compile(r"imazu(\d\d)")
G = 9.81  # m/s^2


@cache
def table() -> dict:
    """The case table and its scaling (``data/imazu.toml``)."""
    return tomllib.loads(DATA.read_text())


def names() -> list[str]:
    """``imazu01`` .. ``imazu22``."""
    return [f"imazu{int(c):02d}" for c in sorted(table()["cases"], key=int)]


def case_of(name: str) -> int | None:
    """The case number of a built-in name (``imazu05`` -> 5), None for any other name."""
    m = _NAME.fullmatch(name)
    if m is None or str(int(m.group(1))) not in table()["cases"]:
        return None
    return int(m.group(1))


def start_lengths() -> float:
    """The own ship's start distance to the CPA point, own-ship lengths: the table's 6 NM in
    metres over the COLREG scores' reference ship length (``common/data/colreg.toml``), 111.1 L."""
    sc = table()["scaling"]
    return sc["table_distance"] * sc["nautical_mile_m"] / encounters.load_params().reference_length_m


def cruise_speed(kind: str) -> float:
    """The own ship's cruise speed, m/s: its autonomy parameter file's ``cruise_speed``
    (the steady surge at its cruise shaft speed)."""
    path = vessels.get(kind).autonomy
    if path is None:
        raise ValueError(f"{kind} is not autonomous: an Imazu own ship must be one of {vessels.autonomous_names()}")
    return float(tomllib.loads(Path(path).read_text())["parameters"]["cruise_speed"])


def _rotated(px: float, py: float, turn: float) -> tuple[float, float]:
    c, s = math.cos(turn), math.sin(turn)
    return c * px - s * py, s * px + c * py


def document(case: int, kind: str = "onrt", seed: int | None = None, start: float | None = None) -> dict:
    """The scenario of ``case`` for an own ship of ``kind`` as a TOML document (a dict);
    with ``seed`` a variant jittered within the table's ``[jitter]`` bounds. ``start``: the
    start distance in own-ship lengths instead of :func:`start_lengths` (every distance of the
    case follows it; for short tests only: below 2 r_min some targets start inside r_min)."""
    t = table()
    sc, jit = t["scaling"], t["jitter"]
    entry = t["cases"][str(case)]
    own = vessels.get(kind)
    L, V = own.length, cruise_speed(kind)
    d = (start_lengths() if start is None else float(start)) * L
    scale = d / sc["table_distance"]  # m per NM of the table
    fn = V / math.sqrt(G * L)
    rng = np.random.default_rng(np.random.SeedSequence([seed, case])) if seed is not None else None
    cpa = (d, 0.0)
    traffic = []
    for i, (x, y, psi, _u) in enumerate(entry["targets"]):
        tkind = kind
        # Imazu's convention: every target reaches the CPA point when the own ship does, so its
        # speed ratio is its distance over the own ship's (the table's u column disagrees for
        # some targets from abaft the beam: data/imazu.toml)
        ratio = math.hypot(x, y) / sc["table_distance"]
        speed = ratio * fn * math.sqrt(G * vessels.get(tkind).length)
        px, py = x * scale, y * scale  # relative to the CPA point
        if rng is not None:
            speed *= 1.0 + rng.uniform(-jit["speed_ratio"], jit["speed_ratio"])
            turn = math.radians(rng.uniform(-jit["bearing_deg"], jit["bearing_deg"]))
            qx, qy = _rotated(px, py, turn)
            if math.hypot(cpa[0] + qx, cpa[1] + qy) < jit["min_start_lengths"] * L:
                turn = -turn  # it would start too near the own ship: the mirrored draw
                qx, qy = _rotated(px, py, turn)
            px, py = qx, qy
            psi += math.degrees(turn)
            off = rng.uniform(-jit["cpa_offset_lengths"], jit["cpa_offset_lengths"]) * L
            h = math.radians(psi)  # shifted sideways (to starboard of its course for off > 0)
            px, py = px - math.sin(h) * off, py + math.cos(h) * off
        traffic.append(
            {
                "id": f"target{i + 1}",
                "kind": tkind,
                "start": [round(cpa[0] + px, 4), round(cpa[1] + py, 4)],
                "heading_deg": round(psi, 4),
                "speed": round(speed, 5),
                "behaviour": "keep",
            }
        )
    goal = d + sc["goal_beyond_factor"] * d
    name = f"imazu{case:02d}" if seed is None else f"imazu{case:02d}-seed{seed}"
    return {
        "name": name,
        "description": f"Imazu case {case} ({entry['note'] or 'Sawada et al. 2021, Table 4'}) for a {kind} own ship, "
        f"L = {L:g} m, {V:g} m/s; distances in own-ship lengths"
        + (f"; seeded variant {seed}" if seed is not None else ""),
        "seed": case if seed is None else int(seed),
        "time_limit": round(sc["time_limit_factor"] * goal / V, 1),
        "control_hz": 10.0,
        "stuck": {"window": round(max(60.0, 2.0 * d / V), 1)},
        "area": {"x_min": -d, "x_max": goal + d, "y_min": -1.5 * d, "y_max": 1.5 * d},
        "ais": {"range": round(sc["ais_range_factor"] * d, 3)},
        "vessels": [
            {
                "id": "own",
                "kind": kind,
                "start": [0.0, 0.0],
                "heading_deg": 0.0,
                "speed": round(V, 5),
                "under_way": True,
                "mission": {"goal": [goal, 0.0], "acceptance_radius": sc["acceptance_lengths"] * L},
                "lidar": {"range_max": round(sc["lidar_range_lengths"] * L, 3)},
            }
        ],
        "traffic": traffic,
    }


def text(case: int, kind: str = "onrt", seed: int | None = None, start: float | None = None) -> str:
    """:func:`document` as TOML text."""
    return f"# Imazu case {case}: generated by shipsim (services/world/imazu.py)\n" + tomli_w.dumps(
        document(case, kind, seed, start)
    )


def scenario(case: int, kind: str = "onrt", seed: int | None = None, start: float | None = None):
    """The :class:`~.scenario.Scenario` of ``case`` for an own ship of ``kind`` (rebuilt for
    another kind by ``with_kind``); ``start`` as in :func:`document`."""
    from . import scenario as sc

    name = f"imazu{case:02d}"
    s = sc.parse(text(case, kind, seed, start), name)
    s.imazu = (case, seed, start)
    return s
