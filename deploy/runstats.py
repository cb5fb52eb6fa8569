"""Run statistics: a run's summary from its messages.

May touch: the message types. Pure: fed messages (from a live subscription, a composed
run or a recording), it computes what ``summary.json`` reports, so every way of running
a scenario summarises it the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from shipsim.common.geometry import wrap_angle
from shipsim.common.messages import ActuatorCommand, Clearance, Contact, Guidance, Message, Verdict, VesselState

#: Guidance modes in which the heading error counts (steering toward a desired heading).
STEERING_MODES = ("goal", "avoid", "hold")


@dataclass
class _Vessel:
    guidance: list = field(default_factory=list)  # (stamp, active waypoint, heading error deg or None, mode)
    states: dict = field(default_factory=dict)  # stamp -> (x, y)
    poses: dict = field(default_factory=dict)  # stamp -> (x, y, psi, u, v) for the encounters
    clearance: list = field(default_factory=list)  # (stamp, min clearance)
    contacts: list = field(default_factory=list)  # (stamp, other id, other kind) of contact begins
    commands: list = field(default_factory=list)  # (stamp, {field: value}) of every command
    layers: dict = field(default_factory=dict)  # planner, governor, controller (from the guidance)
    limited: list = field(default_factory=list)  # (stamp, limit reason) of governed guidance


class RunStats:
    """Collects what a summary needs; :meth:`summary` computes it.

    Parameters
    ----------
    vessels : iterable of str
        Every vessel of the run.
    autonomous : iterable of str
        The autonomous ones (their waypoints, path and heading error are reported); the
        own ships, not the targets.
    fleet : Fleet, optional
        The run's fleet: with it and more than one vessel, the summary carries each
        autonomous vessel's encounters with every other vessel (CPA, type, COLREG scores,
        :mod:`shipsim.common.colreg_score`; hull lengths and LiDAR ranges from it).
    ais_range : dict or float, optional
        Detection range of the encounters, m, when the run has AIS: per own ship (vessel id
        -> m) or one for all (default: each own ship's LiDAR range).
    targets : iterable of str
        The target ships: their contacts among themselves (or with obstacles) are counted
        apart (``target_contacts``), never in ``contacts``; their clearance is not the run's.
    """

    def __init__(self, vessels, autonomous, fleet=None, ais_range: dict | float | None = None, targets=()) -> None:
        self.vessels = {vid: _Vessel() for vid in vessels}
        self.autonomous = [v for v in autonomous]
        self.fleet = fleet
        self.ais_range = ais_range
        self.targets = set(targets)
        self.end: Verdict | None = None
        self.verdict: Verdict | None = None
        self.first_state_wall: float | None = None

    def add(self, msg: Message) -> None:
        """Take one message (others than those below are ignored)."""
        if isinstance(msg, Verdict):  # (first: a message without vessel_id costs getattr an exception)
            self.verdict = msg
            if self.end is None and msg.outcome != "running":
                self.end = msg
            return
        track = self.vessels.get(getattr(msg, "vessel_id", None))
        if track is None:
            return
        if isinstance(msg, VesselState):
            track.states[msg.stamp] = (msg.x, msg.y)
            track.poses[msg.stamp] = (msg.x, msg.y, msg.psi, msg.u, msg.v)
        elif isinstance(msg, Guidance):
            err = abs(math.degrees(wrap_angle(msg.psi_d - msg.psi))) if msg.mode in STEERING_MODES else None
            track.guidance.append((msg.stamp, msg.active_waypoint, err, msg.mode))
            if not track.layers:  # a version-1 guidance is the paper's layers: no governor, the paper PID
                track.layers = {
                    "planner": msg.planner,
                    "governor": bool(msg.governor),
                    "controller": msg.controller or "paper",
                }
            if msg.limit_reason is not None:
                track.limited.append((msg.stamp, msg.limit_reason))
        elif isinstance(msg, ActuatorCommand):
            track.commands.append((msg.stamp, msg.actuators.values()))
        elif isinstance(msg, Clearance):
            track.clearance.append((msg.stamp, msg.min_clearance))
        elif isinstance(msg, Contact) and msg.event == "begin":
            track.contacts.append((msg.stamp, msg.other_id, msg.other_kind))

    def end_time(self, limit: float = math.inf) -> float:
        """Simulation time at which the run ended: the world's verdict; without one (a run
        cut short) the last state, s."""
        if self.end is not None:
            return min(self.end.stamp, limit)
        last = max((max(t.states) for t in self.vessels.values() if t.states), default=0.0)
        return min(last, limit)

    def summary(self, outcome: str, limit: float = math.inf) -> dict:
        """The summary fields of one run that ended with ``outcome``."""
        sim = self.end_time(limit)
        reached, length, errors, min_c = 0, 0.0, [], math.inf
        for vid in self.autonomous:
            t = self.vessels[vid]
            guidance = [g for g in t.guidance if g[0] <= sim]
            if guidance:
                reached += max(g[1] for g in guidance)
                errors += [g[2] for g in guidance if g[2] is not None]
            pts = [t.states[k] for k in sorted(t.states) if k <= sim]
            length += sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))
        events, among = set(), set()  # a vessel-vessel contact is reported by both hulls: count it once
        for vid, t in self.vessels.items():
            for stamp, other, kind in t.contacts:
                if stamp <= sim:
                    event = (frozenset((vid, other)) if kind == "vessel" else (vid, other), stamp)
                    if vid in self.targets and (kind != "vessel" or other in self.targets):
                        among.add(event)  # between targets (or a target aground): not the own ship's
                    else:
                        events.add(event)
        for vid, t in self.vessels.items():
            if vid in self.targets:
                continue
            values = [c for s, c in t.clearance if s <= sim]
            if values:
                min_c = min(min_c, min(values))
        layers = [self.vessels[vid].layers for vid in self.autonomous if self.vessels[vid].layers]
        limited = [r for vid in self.autonomous for s, r in self.vessels[vid].limited if s <= sim]
        extra = {"target_contacts": len(among)} if self.targets else {}
        return {
            "outcome": outcome,
            "waypoints_reached": reached,
            "contacts": len(events),
            **extra,
            "min_clearance_m": None if math.isinf(min_c) else round(min_c, 3),
            "sim_time_s": round(sim, 3),
            "path_length_m": round(length, 2),
            "mean_abs_heading_error_deg": round(sum(errors) / len(errors), 3) if errors else None,
            **_layers(layers),
            "governor_limited_fraction": (
                round(sum(r != "clear" for r in limited) / len(limited), 4) if limited else None
            ),
            "command_rate_mean_abs": command_rates(
                [c for vid in self.autonomous for c in [self.vessels[vid].commands] if c], sim
            ),
            **self.encounter_fields(sim),
        }

    def encounter_fields(self, until: float = math.inf) -> dict:
        """``cpa_min_m``, ``r_min_m``, ``colreg_score``, ``encounter_types`` and ``encounters``
        of every autonomous vessel against every other vessel, up to ``until`` (none of
        them for a single-vessel run or without the fleet)."""
        if self.fleet is None or len(self.vessels) < 2 or not self.autonomous:
            return {}
        from shipsim.common import colreg_score, encounters

        info = {v.vessel_id: v for v in self.fleet.vessels}
        tracks = {}
        for vid, t in self.vessels.items():
            stamps = sorted(k for k in t.poses if k <= until)
            if len(stamps) < 2 or vid not in info:
                continue
            x, y, psi, u, v = (list(c) for c in zip(*(t.poses[k] for k in stamps)))
            tracks[vid] = encounters.Track.from_body(vid, stamps, x, y, psi, u, v, info[vid].length)
        own = [vid for vid in self.autonomous if vid in tracks]
        reach = self.ais_range if isinstance(self.ais_range, dict) else {}
        rng = {
            vid: reach.get(vid)
            or (None if isinstance(self.ais_range, dict) else self.ais_range)
            or info[vid].lidar.range_max
            for vid in own
        }
        return colreg_score.summary_fields(colreg_score.evaluate(tracks, own, rng))


def _layers(layers: list[dict]) -> dict:
    """planner, governor, controller of the autonomous vessels (one value if all agree, else
    the values joined by commas; None without guidance)."""
    out = {}
    for name in ("planner", "governor", "controller"):
        values = sorted({str(x[name]) if not isinstance(x[name], bool) else x[name] for x in layers}, key=str)
        out[name] = None if not values else values[0] if len(values) == 1 else ",".join(map(str, values))
    return out


def command_rates(tracks: list[list], until: float = math.inf) -> dict[str, float]:
    """Mean absolute rate of change of each command field (its unit per s: rad/s of rudder,
    rad/s per s of shaft speed), over consecutive commands of each vessel up to ``until``,
    averaged over the vessels that have the field."""
    sums: dict[str, list[float]] = {}
    for track in tracks:
        cmds = [c for c in track if c[0] <= until]
        per: dict[str, float] = {}
        span = cmds[-1][0] - cmds[0][0] if len(cmds) > 1 else 0.0
        if span <= 0:
            continue
        for (_, a), (_, b) in zip(cmds, cmds[1:]):
            for name, value in b.items():
                per[name] = per.get(name, 0.0) + abs(value - a.get(name, value))
        for name, total in per.items():
            sums.setdefault(name, []).append(total / span)
    return {name: round(sum(v) / len(v), 4) for name, v in sorted(sums.items())}
