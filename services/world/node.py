"""The world service: serves the scenario and judges every vessel against it.

May touch: the bus (``world/geometry``, ``world/fleet``, ``mission/<vid>`` published once
and served as queryables; ``vessel/*/state`` in, and the last one served as a queryable so
that a restarted dynamics resumes from it; in realtime ``vessel/*/guidance`` in, the last
one served likewise so that a restarted autonomy resumes at its waypoint;
``vessel/<vid>/clearance`` and ``vessel/<vid>/contact`` out), the scenario file named on
the command line.

Lockstep: on Tick k it waits for state_k of every vessel, judges them together and
publishes clearance_k (and any contact events), then reports done. Realtime: every state
that arrives is judged against the latest states of the others.
"""

from __future__ import annotations

import argparse
import queue
import sys
import threading

from shipsim.common import keys
from shipsim.common.bus import Bus, for_vessel
from shipsim.common.lockstep import StampedInbox, serve_mode
from shipsim.common.messages import (Clearance, Contact, Fleet, Guidance, Mission, Point2, Tick, VesselState,
                                     WorldGeometry)
from shipsim.common.service import EXIT_USAGE, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments

from . import scenario as sc
from .judge import Judge

SERVICE = "world"


class WorldNode:
    """Serves one scenario on a bus and judges the vessels (see the module docstring)."""

    def __init__(self, bus: Bus, scenario: sc.Scenario) -> None:
        self.bus = bus
        self.geometry: WorldGeometry = scenario.geometry()
        self.fleet: Fleet = scenario.fleet()
        self.missions: dict[str, Mission] = {m.vessel_id: m for m in scenario.missions()}
        self.vids = [v.vessel_id for v in self.fleet.vessels]
        self.judge = Judge(self.geometry, {v.vessel_id: (v.length, v.beam) for v in self.fleet.vessels})
        self.inbox = StampedInbox()
        self.min_clearance = {vid: float("inf") for vid in self.vids}
        self._arrived: queue.SimpleQueue = queue.SimpleQueue()
        self._clear = {vid: bus.publisher(keys.clearance(bus.run, vid), Clearance) for vid in self.vids}
        self._contact = {vid: bus.publisher(keys.contact(bus.run, vid), Contact) for vid in self.vids}
        run = bus.run
        bus.serve(keys.geometry(run), self.geometry)
        bus.serve(keys.fleet(run), self.fleet)
        for vid, m in self.missions.items():
            bus.serve(keys.mission(run, vid), m)
        self.last_state: dict[str, VesselState] = {}
        for vid in self.vids:
            bus.subscribe(keys.state(run, vid), VesselState, self._on_state, check=for_vessel(vid))
            bus.serve_latest(keys.state(run, vid), lambda vid=vid: self.last_state.get(vid))
        bus.set_details(lambda: {f"{vid}.min_clearance": self.min_clearance[vid] for vid in self.vids}
                        | {f"{vid}.contacts": self.judge.contact_counts.get(vid, 0) for vid in self.vids})
        self.realtime = False

    def keep_guidance(self) -> None:
        """Realtime: keep each vessel's last Guidance and serve it on its guidance key, so
        that a restarted autonomy goes on from the waypoint it had reached (in lockstep a
        crash ends the run, and the extra subscription would only cost time)."""
        self.last_guidance: dict[str, Guidance] = {}
        for vid in self.vids:
            self.bus.subscribe(keys.guidance(self.bus.run, vid), Guidance,
                               lambda k, m: self.last_guidance.__setitem__(m.vessel_id, m), check=for_vessel(vid))
            self.bus.serve_latest(keys.guidance(self.bus.run, vid), lambda vid=vid: self.last_guidance.get(vid))

    def _on_state(self, key: str, msg: VesselState) -> None:  # a Zenoh callback: store only
        self.inbox.put(msg.vessel_id, msg.stamp, msg)
        self.last_state[msg.vessel_id] = msg
        if self.realtime:
            self._arrived.put(msg)

    def run_realtime(self, stop: threading.Event) -> None:
        """Judge every state as it arrives, against the latest states of the others."""
        while not stop.is_set():
            try:
                msg = self._arrived.get(timeout=0.2)
            except queue.Empty:
                continue
            poses = {vid: s for vid in self.vids if (s := self.inbox.latest(vid)) is not None}
            self._judge(poses, msg.stamp, only=msg.vessel_id)

    def _judge(self, states: dict[str, VesselState], t: float, only: str | None = None) -> None:
        assessments, events = self.judge.assess({vid: (s.x, s.y, s.psi) for vid, s in states.items()})
        for ev in events:
            pub = self._contact[ev.vessel_id]
            pub.put(Contact(stamp=t, seq=pub.next_seq(), vessel_id=ev.vessel_id, other_id=ev.other_id,
                            other_kind=ev.other_kind, event=ev.event, point=Point2(x=ev.x, y=ev.y),
                            depth=ev.depth))
            if ev.event == "begin":
                self.bus.log.warning("t = %.2f s: %s in contact with %s %s", t, ev.vessel_id, ev.other_kind,
                                     ev.other_id)
        for vid, a in assessments.items():
            if only is not None and vid != only:
                continue
            self.min_clearance[vid] = min(self.min_clearance[vid], a.min_clearance)
            pub = self._clear[vid]
            pub.put(Clearance(stamp=t, seq=pub.next_seq(), vessel_id=vid, min_clearance=a.min_clearance,
                              nearest_id=a.nearest_id, in_contact=a.in_contact,
                              contacts=self.judge.contact_counts.get(vid, 0)))

    def on_tick(self, tick: Tick, stop: threading.Event) -> None:
        states = self.inbox.wait(self.vids, tick.t, stop)
        if states is not None:
            self._judge(states, tick.t)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.world",
                                description="World service: serves geometry, fleet and missions of a scenario, "
                                            "and judges clearance and contacts of every vessel.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE", help="built-in scenario or scenario file")
    p.add_argument("--vessel-kind", choices=("onrt", "otter", "kvlcc2"), default=None,
                   help="make every autonomous vessel of this kind")
    p.add_argument("--seed", type=int, default=None, help="run seed instead of the scenario's")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--mode", dest="clock_mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="clock mode (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = sc.load(args.scenario)
        if args.vessel_kind:
            scenario = scenario.with_kind(args.vessel_kind)
        if args.seed is not None:
            if args.seed < 0:
                raise sc.ScenarioError(["--seed must be >= 0"])
            scenario = scenario.with_seed(args.seed)
    except sc.ScenarioError as exc:
        for line in exc.problems:
            print(line, file=sys.stderr)
        return EXIT_USAGE
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    bus = open_bus(args.name, args.run, args)
    try:
        node = WorldNode(bus, scenario)
        log.info("%s: %d obstacles, vessels %s", scenario.name, len(node.geometry.obstacles), ", ".join(node.vids))
        node.realtime = args.clock_mode == "realtime"
        if node.realtime:
            node.keep_guidance()
        serve_mode(bus, args.clock_mode, lambda tick: node.on_tick(tick, stop), lambda: node.run_realtime(stop), stop)
    finally:
        bus.close()
    return 0
