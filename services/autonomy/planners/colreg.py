"""The ``colreg`` planner: COLREG rules 8 and 13-17 against the ships AIS reports, by a
scenario-based MPC (Johansen, Perez and Cristofaro 2016, IEEE T-ITS 17(12); not the paper's
planner), with the paper's LiDAR cost function under it for what AIS does not show.

May touch: numpy, the SB-MPC cost (:mod:`.sbmpc`) and its two-segment candidates
(:mod:`.branching`), the paper planner (:mod:`.paper`), the
encounter classification (:mod:`shipsim.common.encounters`, ``common/data/colreg.toml``), the
planner's parameters (:func:`~shipsim.services.autonomy.colreg_params.load_colreg`), the
vessel registry (hull length). Pure: it is given the AIS reports its vessel received
(``observe_ais``), its own pose, scan and active waypoint; never another vessel's state.

Per control step (:meth:`ColregPlanner.plan_pose`):

1. **Targets**: each AIS report moved on to now at its reported velocity (straight-line
   prediction, Johansen section III-B).
2. **Encounters**: each target's encounter type is judged when it is first a risk, with the
   geometry of rules 13-15 that shipsim scores by (:func:`shipsim.common.encounters.classify`,
   the same thresholds), and kept until the target is ``clear_lengths`` away and opening:
   head-on (rule 14) and crossing from starboard (rule 15): give way, never to port, not
   ahead of it; crossing from port and overtaken (rule 17): stand on, keep course and speed
   (the target's risk is not counted and any offset costs ``kappa_stand_on``) until the
   give-way vessel is within ``stand_on_act_lengths`` and its straight-line CPA is still
   below d_safe (it failed to act: rule 17 a(ii)); then act, not to port for a crossing
   target (rule 17(c)); overtaking (rule 13): keep clear (the risk alone). A manoeuvre
   chosen for another target gives up standing on: every held target is released then, and
   one first met while manoeuvring is not held (ours, rules 2 and 8).
3. **Behaviour** (every ``decision_period`` s): the candidate course offset and speed
   factor (the shaft speed asked of the pilot, as a fraction of cruise) of least SB-MPC
   cost (:func:`.sbmpc.evaluate`: predicted collision risk within d_safe, the COLREG costs,
   the cost of deviating, with a starboard preference, and hysteresis), added to the bearing
   to the active waypoint. Candidates of 0 or at least 30 deg (the data files) make an action
   readily apparent (rule 8(b)); the horizon of 120 L sees every risk of the Imazu cases at
   AIS range (early action, rule 8(a)); offset 0 once clear is the return to the route. Each
   candidate is also tried as the first of two segments (:mod:`.branching`): held for
   ``return_after_lengths`` L, then back to the route at cruise ("slow down, let it draw
   ahead, cross astern" can be predicted).
4. **Local layer**: the paper's cost function (eqs. 12-16, the vessel's ``r_avoid``) steers
   that course among the bearings safe in this scan: static obstacles and whatever AIS does
   not report; the pilot's governor (with its moving-ship rule) is under it.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common import encounters as en
from shipsim.common import vessels

from .. import moving as mv
from . import branching
from .base import Plan
from .paper import PaperPlanner
from .sbmpc import Targets, evaluate

#: The COLREG terms of each encounter type: (port turn costs, crossing ahead costs, stands on).
ROLES = {
    "head_on": (True, False, False),
    "crossing_give_way": (True, True, False),
    "crossing_stand_on": (True, False, True),
    "overtaken": (False, False, True),
    "overtaking": (False, False, False),
    "none": (False, False, False),
}


class Encounter:
    """What the planner keeps about one target: its encounter type and whether, as the
    stand-on vessel, it may act."""

    def __init__(self, kind: str, d_safe: float) -> None:
        self.type = kind
        self.released = False
        self.d_safe = d_safe


class ColregPlanner:
    """Parameters (``params``): the vessel's AutonomyParams (its kind, whose
    ``data/colreg_<kind>.toml`` is loaded, its cruise speed and the paper's r_avoid, half beam and
    margin for the local layer), or ``colreg_params`` given directly (then ``length``, m, too)."""

    name = "colreg"

    def __init__(self, params, colreg_params=None, length: float | None = None) -> None:
        from shipsim.services.autonomy.colreg_params import load_colreg

        kind = getattr(params, "kind", "")
        self.c = colreg_params if colreg_params is not None else load_colreg(kind)
        self.length = float(length) if length is not None else vessels.get(kind).length
        self.speed = float(params.cruise_speed)
        self.rules = en.load_params()
        self.local = PaperPlanner(params)
        off = np.radians(np.asarray(self.c.course_offsets_deg, dtype=float))
        fac = np.asarray(self.c.speed_factors, dtype=float)
        returns = np.asarray(self.c.return_after_lengths, dtype=float) * self.length / self.speed
        # every (offset, speed factor) pair, held and with each return time
        self.offsets, self.factors, self.t_return = branching.candidates(
            np.repeat(off, len(fac)), np.tile(fac, len(off)), returns
        )
        self.factor = 1.0
        self.reports: dict[str, object] = {}
        self.encounters: dict[str, Encounter] = {}
        self.chi = 0.0
        self.t_decided = -math.inf
        self.decisions = 0

    def local_scan(self, t: float, x: float, y: float, psi: float, ranges, bearings) -> np.ndarray:
        """The scan of the local layer: the returns on the reported hulls of the AIS targets
        taken out (+inf; the SB-MPC keeps clear of them, the governor still sees them)."""
        out = np.array(ranges, dtype=float, copy=True)
        if not self.reports:
            return out
        for tgt in mv.targets_from_ais(list(self.reports.values()), t):
            out[mv.returns_of(out, bearings, x, y, psi, tgt)] = np.inf
        return out

    def observe_ais(self, t: float, reports) -> None:
        """The AIS reports (``AisReport``) received before ``t`` (s): the latest of each vessel."""
        for r in reports:
            old = self.reports.get(r.source_id)
            if old is None or r.stamp >= old.stamp:
                self.reports[r.source_id] = r

    # -- the plain interface: no pose; the colreg planner needs it
    def plan(self, ranges: np.ndarray, bearings: np.ndarray, psi: float, psi_goal: float) -> Plan:
        """Without a pose the targets cannot be placed: the paper's local choice toward the goal."""
        return self.local.plan(ranges, bearings, psi, psi_goal)

    def targets_now(self, t: float) -> tuple[list[str], np.ndarray]:
        """Ids and (x, y, vx, vy) rows (m, m/s) of the reported vessels moved on to ``t`` (s)."""
        ids = sorted(self.reports)
        rows = np.zeros((len(ids), 4))
        for j, vid in enumerate(ids):
            r = self.reports[vid]
            vx, vy = r.sog * math.cos(r.cog), r.sog * math.sin(r.cog)
            dt = max(0.0, t - r.stamp)
            rows[j] = (r.x + vx * dt, r.y + vy * dt, vx, vy)
        return ids, rows

    def classify(self, x: float, y: float, psi: float, row: np.ndarray, heading: float, t: float) -> str:
        """The encounter type of a target now (rules 13-15, as shipsim scores it)."""
        own = en.Track(
            "own",
            np.array([t]),
            np.array([x]),
            np.array([y]),
            np.array([psi]),
            np.array([self.speed * math.cos(psi)]),
            np.array([self.speed * math.sin(psi)]),
            self.length,
        )
        tgt = en.Track(
            "target",
            np.array([t]),
            np.array([row[0]]),
            np.array([row[1]]),
            np.array([heading]),
            np.array([row[2]]),
            np.array([row[3]]),
            self.length,
        )
        return en.classify(en.Pair(own, tgt), 0, self.rules)

    def _update_encounters(self, t: float, x: float, y: float, psi: float, ids, rows) -> None:
        c, L = self.c, self.length
        vx, vy = self.speed * math.cos(psi), self.speed * math.sin(psi)
        for vid, row in zip(ids, rows):
            dx, dy = row[0] - x, row[1] - y
            rng = math.hypot(dx, dy)
            dcpa, _ = en.predicted_cpa(dx, dy, row[2] - vx, row[3] - vy)
            opening = dx * (row[2] - vx) + dy * (row[3] - vy) > 0
            e = self.encounters.get(vid)
            if e is not None and e.type != "none" and opening and rng > c.clear_lengths * L:
                e = None  # clear: the encounter is over
            if e is None or e.type == "none":
                # a target first seen inside d_safe: not nearer than it is (ours, not Johansen's)
                d_safe = min(c.d_safe_lengths * L, c.inside_factor * rng)
                e = Encounter(self.classify(x, y, psi, row, self.reports[vid].heading, t), d_safe)
                # met while manoeuvring: not the stand-on vessel's kept course and speed (ours)
                e.released = bool(branching.moved(self.chi, self.factor))
                self.encounters[vid] = e
            if ROLES[e.type][2] and not e.released:
                if rng < c.stand_on_act_lengths * L and dcpa < e.d_safe and not opening:
                    e.released = True  # the give-way vessel has not acted: rule 17 a(ii)

    def decide(self, t: float, x: float, y: float, psi: float, psi_goal: float, reach: float) -> tuple[float, float]:
        """The course offset (rad, starboard positive) and speed factor of least SB-MPC cost now; ``reach``: the
        time to the active waypoint at cruise speed, s (nothing after it is predicted)."""
        ids, rows = self.targets_now(t)
        self._update_encounters(t, x, y, psi, ids, rows)
        roles = np.array([ROLES[self.encounters[v].type] for v in ids], dtype=bool).reshape(-1, 3)
        hold = roles[:, 2] & ~np.array([self.encounters[v].released for v in ids], dtype=bool)
        d_safe = np.array([self.encounters[v].d_safe for v in ids])
        tg = Targets(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], roles[:, 0], roles[:, 1], hold, d_safe)
        cost, _ = evaluate(
            x,
            y,
            psi,
            psi_goal,
            self.offsets,
            self.factors,
            self.speed,
            self.length,
            tg,
            self.chi,
            self.factor,
            self.c,
            reach,
            self.t_return,
        )
        self.decisions += 1
        k = int(np.argmin(cost))
        if branching.moved(self.offsets[k], self.factors[k]):
            # a manoeuvre (for another target): the course and speed a stand-on vessel keeps are
            # given up, so it keeps clear of every target from here (rules 2 and 8; ours)
            for v in ids:
                if ROLES[self.encounters[v].type][2]:
                    self.encounters[v].released = True
        return float(self.offsets[k]), float(self.factors[k])

    def plan_pose(
        self,
        t: float,
        x: float,
        y: float,
        psi: float,
        target: tuple[float, float],
        ranges: np.ndarray,
        bearings: np.ndarray,
        psi_goal: float,
    ) -> Plan:
        """One decision at time ``t`` (s) from the pose (x, y m; psi rad), the active waypoint
        ``target`` (x, y m), the scan and the waypoint's bearing ``psi_goal`` (rad)."""
        if t - self.t_decided >= self.c.decision_period - 1e-9:
            # the prediction ends where the ship could reach its waypoint (there the route turns, or
            # ends), but covers reach_floor_lengths at least: near the goal a closing target is seen
            reach = math.hypot(float(target[0]) - x, float(target[1]) - y) / self.speed
            reach = max(reach, self.c.reach_floor_lengths * self.length / self.speed)
            self.chi, self.factor = self.decide(t, x, y, psi, psi_goal, reach)
            self.t_decided = t
        course = psi_goal + self.chi
        plan = self.local.plan(self.local_scan(t, x, y, psi, ranges, bearings), bearings, psi, course)
        if branching.moved(self.chi, self.factor) and plan.mode == "goal":
            plan.mode = "avoid"
        plan.speed_factor = self.factor
        return plan
