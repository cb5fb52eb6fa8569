"""Foxglove channels for a run: the typed ones of :mod:`.scene` and one json topic per shipsim key.

May touch: ``foxglove`` (channels on the context it is given: whatever sinks that context
has, an MCAP file or a WebSocket server, get the messages).

:meth:`Sink.message` logs one shipsim message: what :class:`~.scene.Scene` makes of it, and
the message itself in its JSON form (:mod:`.jsonform`) on a topic named after its Zenoh key
(:func:`json_topic`), with the JSON Schema of that form. Every message is logged at its own simulation time
(``stamp``, as nanoseconds since 0), so Foxglove's timeline is the run's.
"""

from __future__ import annotations

import json

import foxglove
from foxglove import channels as fc
from foxglove import messages as fm

from shipsim.common.messages import SERVED_MESSAGES, Message

from .jsonform import json_form_schema, to_json
from .scene import Scene

#: Scene topics that hold the static world (latched).
STATIC_SCENE = ("/world/obstacles",)
_TYPED = {
    fm.LaserScan: fc.LaserScanChannel,
    fm.SceneUpdate: fc.SceneUpdateChannel,
    fm.FrameTransforms: fc.FrameTransformsChannel,
}


def json_topic(key: str) -> str:
    """The json topic of a shipsim key: the key without its run id, from the root
    (``shipsim/<run>/vessel/own/state`` -> ``/shipsim/vessel/own/state``), so that a layout
    works for every run."""
    parts = key.split("/", 2)
    return f"/shipsim/{parts[2]}" if len(parts) == 3 and parts[0] == "shipsim" else "/" + key.lstrip("/")


def log_time(stamp: float) -> int:
    """A simulation time (s) as a log time, ns (never negative)."""
    return max(0, int(round(stamp * 1e9)))


class Sink:
    """Logs a run's messages to the channels of ``context`` (created on first use)."""

    def __init__(self, context: foxglove.Context, scene: Scene | None = None) -> None:
        self.context = context
        self.scene = scene or Scene()
        self._typed: dict[str, object] = {}
        self._json: dict[str, foxglove.Channel] = {}
        self.counts: dict[str, int] = {}
        #: The last message of every static topic (scene, served messages): what a viewer
        #: that connects late is sent again (:meth:`relog`).
        self.latched: dict[str, tuple[object, bytes | object, int]] = {}

    def _log(self, topic: str, msg, t: int) -> None:
        ch = self._typed.get(topic)
        if ch is None:
            ch = self._typed[topic] = _TYPED[type(msg)](topic, context=self.context)
        ch.log(msg, log_time=t)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if topic in STATIC_SCENE or topic.endswith(("/hull", "/mission")):
            self.latched[topic] = (ch, msg, t)

    def message(self, key: str, message: Message) -> None:
        """Log one message received on ``key``."""
        t = log_time(message.stamp)
        for topic, msg in self.scene.add(message):
            self._log(topic, msg, t)
        topic = json_topic(key)
        ch = self._json.get(topic)
        if ch is None:
            schema = foxglove.Schema(
                name=message.SCHEMA, encoding="jsonschema", data=json.dumps(json_form_schema(type(message))).encode()
            )
            ch = self._json[topic] = foxglove.Channel(
                topic, schema=schema, message_encoding="json", context=self.context
            )
        data = json.dumps(to_json(message), allow_nan=False).encode()
        ch.log(data, log_time=t)
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if isinstance(message, SERVED_MESSAGES):
            self.latched[topic] = (ch, data, t)

    def relog(self, topic: str) -> bool:
        """Log the last message of a static topic again (for a viewer that subscribed after
        it went out); False if ``topic`` has none."""
        latched = self.latched.get(topic)
        if latched is None:
            return False
        ch, msg, t = latched
        ch.log(msg, log_time=t)
        return True

    def finish(self, stamp: float) -> None:
        """Log what the scene still holds (the last piece of every track)."""
        for topic, msg in self.scene.finish():
            self._log(topic, msg, log_time(stamp))
