"""The world component: serves the scenario, judges every vessel against it, and referees the run.

May touch: its :class:`~shipsim.common.host.ComponentIO` (``world/geometry``,
``world/fleet``, ``mission/<vid>`` published once and served; ``vessel/*/state`` in, the
last one served so that a restarted dynamics resumes from it; in realtime
``vessel/*/guidance`` in, the last one served likewise so that a restarted autonomy resumes
at its waypoint; ``vessel/<vid>/clearance``, ``vessel/<vid>/contact``, ``world/verdict`` and, with traffic,
``vessel/<vid>/ais`` out), the judge, the referee and the AIS schedule. No transport, no files.

Targets (docs/traffic.md): judged like every vessel, but a contact
among targets (or of a target with an obstacle) is an event only: it never ends the run, and
the referee follows the own ships' missions alone.

Lockstep: step k runs once state_k of every vessel is in: the vessels are judged together,
clearance_k and contact events go out, and the verdict of step k (the dynamics integrates
step k only after a ``running`` one). Realtime: every state that arrives is judged against
the latest states of the others, and a verdict follows each.
"""

from __future__ import annotations

import math

from shipsim.common import keys
from shipsim.common.component import Component, LockstepDriver, Stamped, for_vessel
from shipsim.common.messages import AisReport, Clearance, Contact, Guidance, Point2, VesselState, Verdict

from . import scenario as sc
from .ais import Ais
from .judge import Judge
from .referee import Referee, StuckRule


class World(Component):
    """Parameters: the scenario, the clock mode (``lockstep`` or ``realtime``) and an
    earlier time limit than the scenario's, s (None: the scenario's)."""

    name = "world"

    def __init__(self, scenario: sc.Scenario, mode: str = "lockstep", max_time: float | None = None) -> None:
        self.scenario = scenario
        self.mode = mode
        self.geometry = scenario.geometry()
        self.fleet = scenario.fleet()
        self.missions = {m.vessel_id: m for m in scenario.missions()}
        self.vids = [v.vessel_id for v in self.fleet.vessels]
        self.time_limit = min(self.fleet.time_limit, max_time or math.inf)
        self.judge = Judge(self.geometry, {v.vessel_id: (v.length, v.beam) for v in self.fleet.vessels})
        self.hulls = {v.vessel_id: v.length for v in self.fleet.vessels}
        # the own ships: the referee's (a target's mission, progress and contacts among
        # targets never end the run)
        auto = {v.vessel_id for v in self.fleet.vessels if v.autonomous and v.traffic is None}
        self.targets = {v.vessel_id for v in self.fleet.vessels if v.traffic is not None}
        st = scenario.spec.stuck
        self.referee = Referee(
            {vid: m for vid, m in self.missions.items() if vid in auto},
            self.time_limit,
            StuckRule(improvement=st.improvement, window=st.window, enabled=st.enabled),
        )
        self.ais = None
        ais = scenario.spec.ais
        reach = scenario.ais_reach()
        if reach is not None:  # AIS with traffic: every vessel reports to those with an autonomy
            hulls = {v.vessel_id: (v.length, v.beam) for v in self.fleet.vessels}
            self.ais = Ais(hulls, reach, self.fleet.seed, ais)
        self.inbox = Stamped()
        self.min_clearance = {vid: math.inf for vid in self.vids}
        self.last_state: dict[str, VesselState] = {}
        self.last_guidance: dict[str, Guidance] = {}
        self.driver: LockstepDriver | None = None

    def start(self, io) -> None:
        self.io = io
        run = io.run
        self._clear = {vid: io.publisher(keys.clearance(run, vid), Clearance) for vid in self.vids}
        self._contact = {vid: io.publisher(keys.contact(run, vid), Contact) for vid in self.vids}
        self._verdict = io.publisher(keys.verdict(run), Verdict)
        self._ais = {rx: io.publisher(keys.ais(run, rx), AisReport) for rx in (self.ais.receivers if self.ais else ())}
        io.serve(keys.geometry(run), self.geometry)
        io.serve(keys.fleet(run), self.fleet)
        for vid, m in self.missions.items():
            io.serve(keys.mission(run, vid), m)
        for vid in self.vids:
            io.subscribe(keys.state(run, vid), VesselState, self._on_state, check=for_vessel(vid))
            io.serve_latest(keys.state(run, vid), lambda vid=vid: self.last_state.get(vid))
        if self.mode == "realtime":  # a restarted autonomy goes on from the last guidance (in
            for vid in self.vids:  # lockstep a crash ends the run: no need to pay for it)
                io.subscribe(
                    keys.guidance(run, vid),
                    Guidance,
                    lambda k, m: self.last_guidance.__setitem__(m.vessel_id, m),
                    check=for_vessel(vid),
                )
                io.serve_latest(keys.guidance(run, vid), lambda vid=vid: self.last_guidance.get(vid))
        else:
            self.driver = LockstepDriver(io, lambda t, k: self.inbox.has(self.vids, t), self._step)
        io.set_details(
            lambda: (
                {f"{vid}.min_clearance": self.min_clearance[vid] for vid in self.vids}
                | {f"{vid}.contacts": self.judge.contact_counts.get(vid, 0) for vid in self.vids}
                | {"verdict": self.referee.call.outcome}
            )
        )
        io.log.info(
            "%s: %d obstacles, vessels %s", self.scenario.name, len(self.geometry.obstacles), ", ".join(self.vids)
        )

    def _on_state(self, key: str, msg: VesselState) -> None:
        if self.driver is not None and not self.driver.admit(key, msg):
            return
        self.last_state[msg.vessel_id] = msg
        if self.driver is not None:
            self.inbox.put(msg.vessel_id, msg.stamp, msg)
            self.driver.poll()
        else:
            self.inbox.put(msg.vessel_id, msg.stamp, msg)
            poses = {vid: s for vid in self.vids if (s := self.inbox.latest(vid)) is not None}
            self.io.sim_time = msg.stamp
            self._judge(poses, msg.stamp, only=msg.vessel_id)

    def _in_encounter(self, states: dict[str, VesselState]) -> set[str]:
        """The own ships with a target ship within the stuck rule's encounter range
        (``encounter_lengths`` own-ship lengths): their stuck window is paused."""
        if not self.targets:
            return set()
        reach = self.scenario.spec.stuck.encounter_lengths
        out = set()
        for vid, s in states.items():
            if vid in self.targets or vid not in self.hulls:
                continue
            r = reach * self.hulls[vid]
            if any(math.hypot(o.x - s.x, o.y - s.y) <= r for tid, o in states.items() if tid in self.targets):
                out.add(vid)
        return out

    def _step(self, t: float, k: int) -> None:
        self._judge(self.inbox.get(self.vids, t), t, step=k)

    def _judge(
        self, states: dict[str, VesselState], t: float, only: str | None = None, step: int | None = None
    ) -> None:
        assessments, events = self.judge.assess({vid: (s.x, s.y, s.psi) for vid, s in states.items()})
        began = []
        for ev in events:
            pub = self._contact[ev.vessel_id]
            pub.put(
                Contact(
                    stamp=t,
                    seq=pub.next_seq(),
                    vessel_id=ev.vessel_id,
                    other_id=ev.other_id,
                    other_kind=ev.other_kind,
                    event=ev.event,
                    point=Point2(x=ev.x, y=ev.y),
                    depth=ev.depth,
                )
            )
            if ev.event == "begin":
                if ev.vessel_id not in self.targets:  # a contact of targets alone is an event, not the end
                    began.append((ev.vessel_id, f"{ev.other_kind} {ev.other_id}"))
                self.io.log.warning("t = %.2f s: %s in contact with %s %s", t, ev.vessel_id, ev.other_kind, ev.other_id)
        for vid, a in assessments.items():
            if only is not None and vid != only:
                continue
            self.min_clearance[vid] = min(self.min_clearance[vid], a.min_clearance)
            pub = self._clear[vid]
            pub.put(
                Clearance(
                    stamp=t,
                    seq=pub.next_seq(),
                    vessel_id=vid,
                    min_clearance=a.min_clearance,
                    nearest_id=a.nearest_id,
                    in_contact=a.in_contact,
                    contacts=self.judge.contact_counts.get(vid, 0),
                )
            )
        if self.ais is not None:
            for rep in self.ais.step(t, states):
                pub = self._ais[rep.receiver]
                pub.put(
                    AisReport(
                        stamp=t,
                        seq=pub.next_seq(),
                        vessel_id=rep.receiver,
                        source_id=rep.source,
                        x=rep.x,
                        y=rep.y,
                        sog=rep.sog,
                        cog=rep.cog,
                        heading=rep.heading,
                        length=rep.length,
                        beam=rep.beam,
                    )
                )
        was = self.referee.call
        positions = {vid: (s.x, s.y) for vid, s in states.items() if only is None or vid == only}
        call = self.referee.judge(t, positions, began, self._in_encounter(states))
        self._verdict.put(
            Verdict(
                stamp=t,
                seq=self._verdict.next_seq(),
                step=step,
                outcome=call.outcome,
                decided_by=call.vessel_id,
                reason=call.reason,
                waypoints_reached=self.referee.reached,
            )
        )
        if call is not was:
            self.io.log.info("verdict: %s (%s)", call.outcome, call.reason)
