"""The LiDAR service: one 2-D scan per vessel from its state, against the world and the
other vessels' hulls.

May touch: the bus (``world/geometry`` and ``world/fleet`` queried at start;
``vessel/*/state`` in; ``vessel/<vid>/scan`` out).

Lockstep: on Tick k it waits for state_k of every vessel, casts scan_k of each (seeing the
obstacles and every other vessel's hull at its state_k) and reports done. Realtime: each
vessel's LiDAR scans at its own rate from the latest state. Noise and dropout draw from
``SeedSequence(fleet seed, spawn key = the vessel id)``, so a run is reproducible.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import numpy as np

from shipsim.common import keys
from shipsim.common.bus import Bus, for_vessel
from shipsim.common.geometry import primitives
from shipsim.common.lockstep import StampedInbox, serve_mode
from shipsim.common.messages import Fleet, LidarScan, Tick, VesselState, WorldGeometry
from shipsim.common.service import EXIT_INFRA, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments

from .raycast import Grid
from .sensor import Lidar, generator, hull_segments

SERVICE = "lidar"


class LidarNode:
    """Scans for every vessel of the fleet (see the module docstring)."""

    def __init__(self, bus: Bus, geometry: WorldGeometry, fleet: Fleet) -> None:
        self.bus = bus
        seg, circ = primitives(geometry)
        self.grid = Grid(seg, circ)
        self.grid.cast(0.0, 0.0, np.zeros(1), 1.0)  # compile the kernel now, not in step 0
        self.vessels = {v.vessel_id: v for v in fleet.vessels}
        self.lidars = {vid: Lidar(v.lidar, generator(fleet.seed, vid)) for vid, v in self.vessels.items()}
        self.inbox = StampedInbox()
        self.scans = 0
        self.pubs = {vid: bus.publisher(keys.scan(bus.run, vid), LidarScan) for vid in self.vessels}
        for vid in self.vessels:
            bus.subscribe(keys.state(bus.run, vid), VesselState, lambda k, m: self.inbox.put(m.vessel_id, m.stamp, m),
                          check=for_vessel(vid))
        bus.set_details(lambda: {"scans": self.scans, "primitives": len(seg) + len(circ),
                                 "grid_cells": self.grid.nx * self.grid.ny})

    def scan_all(self, states: dict[str, VesselState], vids=None) -> None:
        """Cast and publish the scans of ``vids`` (default: all) from these states."""
        hulls = {vid: hull_segments(s.x, s.y, s.psi, self.vessels[vid].length, self.vessels[vid].beam)
                 for vid, s in states.items()} if len(states) > 1 else {}  # alone: no other hull to see
        for vid in vids or states:
            s = states[vid]
            others = [h for other, h in hulls.items() if other != vid]
            moving = np.vstack(others) if others else None
            lidar = self.lidars[vid]
            ranges = lidar.scan(self.grid, s.x, s.y, s.psi, moving)
            cfg = lidar.cfg
            pub = self.pubs[vid]
            pub.put(LidarScan(stamp=s.stamp, seq=pub.next_seq(), vessel_id=vid, angle_first=float(lidar.bearings[0]),
                              angle_increment=-cfg.resolution, range_min=cfg.range_min, range_max=cfg.range_max,
                              ranges=ranges))
            self.scans += 1

    def on_tick(self, tick: Tick, stop: threading.Event) -> None:
        states = self.inbox.wait(list(self.vessels), tick.t, stop)
        if states is not None:
            self.scan_all(states)

    def prepare(self, t: float, stop: threading.Event) -> bool:
        """Lockstep, worked ahead: the scans of time ``t`` if every state of ``t`` is in."""
        states = self.inbox.wait(list(self.vessels), t, stop, timeout=0.02)
        if states is None:
            return False
        self.scan_all(states)
        return True

    def run_realtime(self, stop: threading.Event) -> None:
        next_due = {vid: time.monotonic() for vid in self.vessels}
        while not stop.is_set():
            now = time.monotonic()
            states = {vid: s for vid in self.vessels if (s := self.inbox.latest(vid)) is not None}
            due = [vid for vid in states if now >= next_due[vid]]
            if due:
                self.scan_all(states, due)
                for vid in due:
                    next_due[vid] += max(1, int((now - next_due[vid]) * self.vessels[vid].lidar.rate) + 1) \
                        / self.vessels[vid].lidar.rate
            waiting = [next_due[vid] for vid in states]
            stop.wait(max(0.005, min(waiting) - time.monotonic()) if waiting else 0.05)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.lidar",
                                description="2-D raycast LiDAR for every vessel of the world's fleet.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--mode", dest="clock_mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="clock mode (default %(default)s)")
    p.add_argument("--world-timeout", type=float, default=60.0,
                   help="longest wait for the world's geometry and fleet, s (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    bus = open_bus(args.name, args.run, args)
    try:
        geometry = bus.query_until(keys.geometry(args.run), WorldGeometry, stop, args.world_timeout)
        fleet = bus.query_until(keys.fleet(args.run), Fleet, stop, args.world_timeout) if geometry else None
        if stop.is_set():
            return 0
        if geometry is None or fleet is None:
            log.error("no world geometry and fleet on %s within %g s: is the world service running?",
                      keys.geometry(args.run), args.world_timeout)
            return EXIT_INFRA
        node = LidarNode(bus, geometry, fleet)
        log.info("%d vessels, %d primitives in %d x %d cells of %.1f m", len(node.vessels),
                 len(node.grid.segments) + len(node.grid.circles), node.grid.nx, node.grid.ny, node.grid.cell)
        serve_mode(bus, args.clock_mode, lambda tick: node.on_tick(tick, stop), lambda: node.run_realtime(stop), stop,
                   prepare=lambda t: node.prepare(t, stop))
    finally:
        bus.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
