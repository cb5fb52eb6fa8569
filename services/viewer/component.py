"""The viewer component: a run's vessel topics and the world's served messages into a Rerun scene.

May touch: its :class:`~shipsim.common.host.ComponentIO` (subscriptions and queries only: the
viewer publishes nothing and is never a lockstep participant), the :class:`~.scene.Scene` and
the Rerun sinks it is handed (closed with it).

It draws what it is given, in the order it comes: per vessel its state, scan, guidance,
clearance and contacts (each only on its own vessel's key), and the world's geometry, fleet
and missions. Those served messages are queried again whenever a service comes alive, so a
viewer started late still draws the map. Batched rows, the track and the LiDAR map are
also sent every ``flush_period`` s (a paused run is drawn up to its last step) and at the end.

The registry (``deploy/registry.py``) runs it in its own process only (``python -m
shipsim.services.viewer``): an observer must never hold the simulation up, and a composed run
draws its ``.rrd`` from the recording after the run instead (``shipsim.sim.draw_views``).
"""

from __future__ import annotations

from shipsim.common import keys
from shipsim.common.component import Component, vessel_of_the_key
from shipsim.common.messages import SERVED_MESSAGES, Clearance, Contact, Guidance, LidarScan, VesselState

#: Vessel topics the view draws, with their message types (ticks, done and health are left out).
TOPICS = {"state": VesselState, "scan": LidarScan, "guidance": Guidance, "clearance": Clearance, "contact": Contact}


class Viewer(Component):
    """Parameters: the :class:`~.scene.Scene` to draw into, the sinks to close with it (an
    object with ``close()``, or None), and how often batched entities are drawn, s."""

    name = "viewer"

    def __init__(self, scene, sinks=None, flush_period: float = 0.5) -> None:
        self.scene = scene
        self.sinks = sinks
        self.flush_period = flush_period
        self._finished = False

    def start(self, io) -> None:
        self.io = io
        for topic, message_type in TOPICS.items():  # the right type on each key, of the key's vessel
            io.subscribe(keys.any_vessel(io.run, topic), message_type, self._draw, check=vessel_of_the_key)
        for key, message_type in zip(keys.served_any(io.run), SERVED_MESSAGES):
            io.subscribe(key, message_type, self._draw)
        io.watch_liveliness(keys.alive_any(io.run), self._on_alive)
        io.set_details(lambda: {"logged": self.scene.logged, "vessels": len(self.scene.vessels)})
        io.every(self.flush_period, self.scene.flush)

    def _draw(self, key: str, msg) -> None:
        self.scene.handle(msg)

    def _on_alive(self, key: str, alive: bool) -> None:
        self.scene.service_liveliness(str(key).rsplit("/", 2)[-2], alive)
        if alive:  # a service (re)started: its served messages may have gone out before we listened
            for served, message_type in zip(keys.served_any(self.io.run), SERVED_MESSAGES):
                for msg in self.io.query(served, message_type, timeout=1.0):
                    self.scene.handle(msg)

    def close(self) -> None:
        if self._finished:
            return
        self._finished = True
        try:
            self.scene.finish()
        finally:
            if self.sinks is not None:
                self.sinks.close()
