"""The autonomy service: the paper's avoidance and heading control for one or more vessels.

May touch: the bus (in: ``vessel/<vid>/state``, ``vessel/<vid>/scan``, ``mission/<vid>``;
out: ``vessel/<vid>/cmd`` and ``vessel/<vid>/guidance``), the parameter files named on the
command line. It never reads the world's geometry: it knows the world through its sensor.

Lockstep: on Tick k it waits for state_k and scan_k of each vessel and answers cmd_k and
guidance_k. Realtime: at ``--rate`` it steps each vessel with its latest state and scan; a
stale scan holds the last desired heading at steerage speed, then stops (see
:mod:`.pilot`); with no state, no command is sent. A restarted realtime autonomy asks the
world for each vessel's last guidance and goes on from the waypoint it names.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import numpy as np

from shipsim.common import keys
from shipsim.common.bus import Bus, for_vessel
from shipsim.common.lockstep import StampedInbox, serve_mode
from shipsim.common.messages import (ActuatorCommand, Guidance, LidarScan, Mission, RudderShaft, Tick, TwinShaft,
                                     VesselState)
from shipsim.common.service import EXIT_INFRA, EXIT_USAGE, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments

from shipsim.common.paramfile import ParamsError, parse_overrides

from . import params as ap
from . import planners
from .pilot import Decision, Pilot

SERVICE = "autonomy"


class AutonomyNode:
    """Pilots for the given vessels (see the module docstring)."""

    def __init__(self, bus: Bus, missions: dict[str, Mission], lidar_rate: float, overrides: dict,
                 params_file=None, planner: str | None = None) -> None:
        self.bus = bus
        self.vids = list(missions)
        self.missions = missions
        self.lidar_rate = lidar_rate
        self.overrides = dict(overrides)
        self.params_file = params_file
        self.planner = planner
        self.pilots: dict[str, Pilot] = {}
        #: Each vessel's last guidance before a restart (the world's): its pilot goes on from it.
        self.resume: dict[str, Guidance] = {}
        self.states = StampedInbox()
        self.scans = StampedInbox()
        self.scan_seen: dict[str, float] = {}
        self.modes: dict[str, str] = {vid: "waiting" for vid in self.vids}
        self.cmd = {vid: bus.publisher(keys.cmd(bus.run, vid), ActuatorCommand) for vid in self.vids}
        self.guid = {vid: bus.publisher(keys.guidance(bus.run, vid), Guidance) for vid in self.vids}
        for vid in self.vids:
            bus.subscribe(keys.state(bus.run, vid), VesselState, lambda k, m: self.states.put(m.vessel_id, m.stamp, m),
                          check=for_vessel(vid))
            bus.subscribe(keys.scan(bus.run, vid), LidarScan, self._on_scan, check=for_vessel(vid))
        bus.set_details(lambda: {f"{vid}.mode": self.modes[vid] for vid in self.vids}
                        | {f"{vid}.waypoint": (self.pilots[vid].wm.index if vid in self.pilots else 0)
                           for vid in self.vids})

    def _on_scan(self, key: str, msg: LidarScan) -> None:
        self.scans.put(msg.vessel_id, msg.stamp, msg)
        self.scan_seen[msg.vessel_id] = time.monotonic()

    def pilot(self, vid: str, kind: str) -> Pilot:
        """The pilot of a vessel, built when its first state tells its kind."""
        if vid not in self.pilots:
            over = dict(self.overrides)
            if self.planner:
                over["planner"] = self.planner
            p = ap.load(kind, self.params_file, over)
            m = self.missions[vid]
            pilot = Pilot(p, m.waypoints, (m.goal.x, m.goal.y), m.acceptance_radius, 1.0 / self.lidar_rate)
            g = self.resume.get(vid)
            if g is not None:  # its active waypoint; every one done if the mission was complete
                pilot.wm.index = pilot.wm.total if g.mode == "complete" else min(g.active_waypoint, pilot.wm.total)
                self.bus.log.info("%s: resuming at waypoint %d of %d (the world's last guidance, t = %.1f s)", vid,
                                  pilot.wm.index, pilot.wm.total, g.stamp)
            self.pilots[vid] = pilot
        return self.pilots[vid]

    def decide(self, state: VesselState, scan: LidarScan | None, age: float, t: float) -> Decision:
        pilot = self.pilot(state.vessel_id, state.kind)
        if scan is not None:
            bearings = scan.angle_first + scan.angle_increment * np.arange(len(scan.ranges))
            d = pilot.step(t, state.x, state.y, state.psi, np.asarray(scan.ranges, dtype=float), bearings, age)
        else:
            bearings = np.zeros(0)
            d = pilot.step(t, state.x, state.y, state.psi, None, None, age)
        self.publish(state.vessel_id, d, t, bearings if len(d.zones) else np.zeros(0))
        return d

    def publish(self, vid: str, d: Decision, t: float, bearings: np.ndarray) -> None:
        act = RudderShaft(**d.command) if "rudder_angle" in d.command else TwinShaft(**d.command)
        pub = self.cmd[vid]
        pub.put(ActuatorCommand(stamp=t, seq=pub.next_seq(), vessel_id=vid, actuators=act))
        if self.modes[vid] != d.mode:
            self.bus.log.info("t = %.1f s: %s %s (waypoint %d of %d)", t, vid, d.mode, d.active_waypoint,
                              self.pilots[vid].wm.total)
        self.modes[vid] = d.mode
        g = self.guid[vid]
        g.put(Guidance(stamp=t, seq=g.next_seq(), vessel_id=vid, planner=self.pilots[vid].planner.name, mode=d.mode,
                       psi=d.psi, psi_goal=d.psi_goal, psi_d=d.psi_d, active_waypoint=d.active_waypoint,
                       distance_to_waypoint=d.distance, r_avoid=self.pilots[vid].p.r_avoid,
                       bearings=bearings, zones=d.zones.astype(np.uint8), costs=d.costs.astype(float)))

    def on_tick(self, tick: Tick, stop: threading.Event) -> None:
        states = self.states.wait(self.vids, tick.t, stop)
        scans = self.scans.wait(self.vids, tick.t, stop) if states is not None else None
        if states is None or scans is None:
            return
        for vid in self.vids:
            self.decide(states[vid], scans[vid], 0.0, tick.t)

    def prepare(self, t: float, stop: threading.Event) -> bool:
        """Lockstep, worked ahead: the commands of time ``t`` if every state and scan of ``t``
        is in (the same decisions as on the tick: they depend on the stamped inputs only)."""
        states = self.states.wait(self.vids, t, stop, timeout=0.02)
        scans = self.scans.wait(self.vids, t, stop, timeout=0.02) if states is not None else None
        if states is None or scans is None:
            return False
        for vid in self.vids:
            self.decide(states[vid], scans[vid], 0.0, t)
        return True

    def run_realtime(self, stop: threading.Event, rate: float) -> None:
        period = 1.0 / rate
        next_t = time.monotonic()
        while not stop.is_set():
            now = time.monotonic()
            for vid in self.vids:
                state = self.states.latest(vid)
                if state is None:
                    continue  # no state: no command
                scan = self.scans.latest(vid)
                age = now - self.scan_seen.get(vid, -1e9)
                self.decide(state, scan, age, state.stamp)
            next_t += period
            stop.wait(max(0.0, next_t - time.monotonic()))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.autonomy",
                                description="Autonomy: LiDAR cost-function avoidance (planner 'paper'), PID heading "
                                            "control and waypoint following for the given vessels.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--vessel", action="append", required=True, metavar="ID", help="vessel to pilot (repeatable)")
    p.add_argument("--planner", default=None, help=f"planner by name (default: the parameter file's; "
                                                     f"known: {', '.join(sorted(planners.PLANNERS))})")
    p.add_argument("--params", default=None, metavar="FILE", help="autonomy parameter file (default: data/paper_<kind>.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one autonomy parameter")
    p.add_argument("--lidar-rate", type=float, default=10.0, help="LiDAR rate for staleness, Hz (default %(default)s)")
    p.add_argument("--rate", type=float, default=10.0, help="realtime control rate, Hz (default %(default)s)")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--mode", dest="clock_mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--mission-timeout", type=float, default=60.0, help="longest wait for each mission, s")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        for vid in args.vessel:
            keys.check_id(vid, "vessel id")
        overrides = parse_overrides(args.set)
        if args.planner and args.planner not in planners.PLANNERS:
            raise ValueError(f"unknown planner {args.planner!r}; one of {', '.join(sorted(planners.PLANNERS))}")
        if not (0 < args.lidar_rate < float("inf") and 0 < args.rate < float("inf")):
            raise ValueError("--lidar-rate and --rate must be finite and > 0")
        for kind in ("onrt", "otter"):  # a bad override or file is a usage error now, not mid-run
            try:
                ap.load(kind, args.params, {**overrides, **({"planner": args.planner} if args.planner else {})})
            except ParamsError as exc:
                if args.params or overrides:
                    raise ValueError(str(exc)) from None
    except (ValueError, ParamsError) as exc:
        print(f"autonomy: {exc}", file=sys.stderr)
        return EXIT_USAGE
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    bus = open_bus(args.name, args.run, args)
    try:
        missions = {}
        for vid in args.vessel:
            m = bus.query_until(keys.mission(args.run, vid), Mission, stop, args.mission_timeout)
            if m is None:
                if not stop.is_set():
                    log.error("no mission for %s on %s within %g s", vid, keys.mission(args.run, vid),
                              args.mission_timeout)
                return 0 if stop.is_set() else EXIT_INFRA
            missions[vid] = m
        node = AutonomyNode(bus, missions, args.lidar_rate, overrides, args.params, args.planner)
        if args.clock_mode == "realtime":  # a restart goes on where the crashed one was
            node.resume = {vid: g[0] for vid in missions
                           if (g := bus.query(keys.guidance(args.run, vid), Guidance, timeout=1.0))}
        log.info("piloting %s", ", ".join(f"{vid} ({len(m.waypoints)} waypoints)" for vid, m in missions.items()))
        serve_mode(bus, args.clock_mode, lambda tick: node.on_tick(tick, stop),
                   lambda: node.run_realtime(stop, args.rate), stop, prepare=lambda t: node.prepare(t, stop))
    finally:
        bus.close()
    return 0
