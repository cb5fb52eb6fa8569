"""The LiDAR component: one 2-D scan per vessel from its state, against the world and the
other vessels' hulls.

May touch: its :class:`~shipsim.common.host.ComponentIO` (``world/geometry`` and
``world/fleet`` queried at start; ``vessel/*/state`` in; ``vessel/<vid>/scan`` out, for every
vessel but the keep and route targets, which are seen but never scan), the raycaster and the
sensor model. No transport.

Lockstep: step k runs once state_k of every vessel is in; scan_k of each vessel sees the
obstacles and every other vessel's hull at its state_k. Realtime: each vessel's LiDAR scans
at its own rate from the latest state. Noise and dropout draw from
``SeedSequence(fleet seed, spawn key = the vessel id)``, so a run is reproducible.
"""

from __future__ import annotations

import numpy as np

from shipsim.common import keys
from shipsim.common.component import FIRST, Component, LockstepDriver, Stamped, StartFailure, for_vessel
from shipsim.common.geometry import primitives
from shipsim.common.messages import Fleet, LidarScan, VesselState, WorldGeometry

from .raycast import Grid
from .sensor import Lidar, generator, hull_segments


class LidarService(Component):
    """Parameters: the clock mode and the longest wait for the world at start, s."""

    name = "lidar"
    delivery = FIRST  # the autonomy waits for its scans: they go out first

    def __init__(self, mode: str = "lockstep", world_timeout: float = 60.0) -> None:
        self.mode = mode
        self.world_timeout = world_timeout
        self.inbox = Stamped()
        self.scans = 0

    def start(self, io) -> None:
        self.io = io
        geometry = io.query_until(keys.geometry(io.run), WorldGeometry, self.world_timeout)
        fleet = io.query_until(keys.fleet(io.run), Fleet, self.world_timeout) if geometry else None
        if geometry is None or fleet is None:
            raise StartFailure(
                f"no world geometry and fleet on {keys.geometry(io.run)} within "
                f"{self.world_timeout:g} s: is the world service running?"
            )
        seg, circ = primitives(geometry)
        self.grid = Grid(seg, circ)
        self.grid.cast(0.0, 0.0, np.zeros(1), 1.0)  # compile the kernel now, not in step 0
        self.vessels = {v.vessel_id: v for v in fleet.vessels}
        self.vids = list(self.vessels)
        # keep and route targets are piloted without a sensor: they are seen, never scan
        self.scanned = [vid for vid, v in self.vessels.items() if v.traffic not in ("keep", "route")]
        self.lidars = {vid: Lidar(self.vessels[vid].lidar, generator(fleet.seed, vid)) for vid in self.scanned}
        self.pubs = {vid: io.publisher(keys.scan(io.run, vid), LidarScan) for vid in self.scanned}
        for vid in self.vessels:
            io.subscribe(keys.state(io.run, vid), VesselState, self._on_state, check=for_vessel(vid))
        io.set_details(
            lambda: {"scans": self.scans, "primitives": len(seg) + len(circ), "grid_cells": self.grid.nx * self.grid.ny}
        )
        if self.mode == "lockstep":
            self.driver = LockstepDriver(
                io,
                lambda t, k: self.inbox.has(self.vids, t),
                lambda t, k: self.scan_all(self.inbox.get(self.vids, t), self.scanned),
            )
        else:
            self.driver = None
            for vid in self.scanned:  # each LiDAR at its own rate
                io.every(1.0 / self.vessels[vid].lidar.rate, lambda vid=vid: self._realtime(vid))
        io.log.info(
            "%d vessels, %d primitives in %d x %d cells of %.1f m",
            len(self.vessels),
            len(seg) + len(circ),
            self.grid.nx,
            self.grid.ny,
            self.grid.cell,
        )

    def _on_state(self, key: str, msg: VesselState) -> None:
        if self.driver is not None and not self.driver.admit(key, msg):
            return
        self.inbox.put(msg.vessel_id, msg.stamp, msg)
        if self.driver is not None:
            self.driver.poll()

    def scan_all(self, states: dict[str, VesselState], vids=None) -> None:
        """Cast and publish the scans of ``vids`` (default: all) from these states."""
        hulls = (
            {
                vid: hull_segments(s.x, s.y, s.psi, self.vessels[vid].length, self.vessels[vid].beam)
                for vid, s in states.items()
            }
            if len(states) > 1
            else {}
        )  # alone: no other hull to see
        for vid in states if vids is None else vids:
            s = states[vid]
            others = [h for other, h in hulls.items() if other != vid]
            moving = np.vstack(others) if others else None
            lidar = self.lidars[vid]
            ranges = lidar.scan(self.grid, s.x, s.y, s.psi, moving)
            cfg = lidar.cfg
            pub = self.pubs[vid]
            pub.put(
                LidarScan(
                    stamp=s.stamp,
                    seq=pub.next_seq(),
                    vessel_id=vid,
                    angle_first=float(lidar.bearings[0]),
                    angle_increment=-cfg.resolution,
                    range_min=cfg.range_min,
                    range_max=cfg.range_max,
                    ranges=ranges,
                )
            )
            self.scans += 1

    def _realtime(self, vid: str) -> None:
        """Realtime: the scan of ``vid`` from the latest states (none before its first state)."""
        states = {v: s for v in self.vids if (s := self.inbox.latest(v)) is not None}
        if vid in states:
            self.io.sim_time = states[vid].stamp
            self.scan_all(states, [vid])
