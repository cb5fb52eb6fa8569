"""The live Foxglove server: a run's messages on a Foxglove WebSocket, as the export writes them.

May touch: its :class:`~shipsim.common.host.ComponentIO` (every message of the run in, the
served keys queried), a ``foxglove`` WebSocket server on the address it is given.

It subscribes to everything under ``shipsim/<run>/`` and logs it through
:class:`~.sink.Sink` to a server of its own (``foxglove.start_server`` on its own context):
Foxglove (app or desktop, "Open connection", Foxglove WebSocket) shows the run live with the
topics and schemas of an exported file. The served messages (geometry, fleet, missions) are
published once at the start; a server that starts after them asks for them when a service
comes alive, as the recorder does. It is an observer: no lockstep participant waits for it.
"""

from __future__ import annotations

import foxglove
from foxglove.websocket import ServerListener

from shipsim.common import codec, keys
from shipsim.common.component import Component, StartFailure
from shipsim.common.messages import SERVED_MESSAGES

from .sink import Sink


class _Latecomers(ServerListener):
    """Sends a viewer that subscribes to a static topic (obstacles, hulls, missions, the
    served messages) its last message again: they went out once, at the start."""

    def __init__(self, sink: Sink) -> None:
        self.sink = sink

    def on_subscribe(self, client, channel) -> None:
        self.sink.relog(channel.topic)


class FoxgloveServer(Component):
    """Parameters
    ----------
    host : str
        Address to bind, loopback by default.
    port : int
        TCP port (0: a free one; the bound one is :attr:`port` once started).
    """

    name = "foxglove"

    def __init__(self, host: str = "127.0.0.1", port: int = 8765) -> None:
        self.bind, self.requested_port = host, int(port)
        self.server = None
        self.port: int | None = None
        self._served: set[str] = set()

    @property
    def url(self) -> str:
        """The WebSocket address to open in Foxglove."""
        return f"ws://{self.bind}:{self.port}"

    def start(self, io) -> None:
        self.io = io
        self.context = foxglove.Context()
        self.sink = Sink(self.context)
        try:
            self.server = foxglove.start_server(
                name=f"shipsim {io.run}",
                host=self.bind,
                port=self.requested_port,
                context=self.context,
                server_listener=_Latecomers(self.sink),
            )
        except Exception as exc:  # the port is taken, the address is not this host's...
            raise StartFailure(f"cannot serve Foxglove on {self.bind}:{self.requested_port}: {exc}") from None
        self.port = self.server.port
        io.subscribe(keys.run_all(io.run), None, self._on_message)
        io.watch_liveliness(keys.alive_any(io.run), self._on_alive)
        io.log.info("Foxglove WebSocket server on %s", self.url)

    def _on_message(self, key: str, message) -> None:
        if isinstance(message, SERVED_MESSAGES):
            if key in self._served:
                return
            self._served.add(key)
        self.sink.message(key, message)

    def _on_alive(self, key: str, alive: bool) -> None:
        if not alive:
            return
        for served in keys.served_any(self.io.run):
            for k, payload, _ in self.io.query_raw(served, timeout=1.0):
                if k not in self._served:
                    try:
                        self._on_message(k, codec.decode(payload))
                    except codec.DecodeError:
                        continue

    def close(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None
