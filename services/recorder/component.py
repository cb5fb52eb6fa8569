"""The recorder component: every sample under ``shipsim/<run>/**`` into an MCAP recording.

May touch: its :class:`~shipsim.common.host.ComponentIO` (raw samples in, the served keys
queried), the :class:`~shipsim.common.mcapfile.Recording` it is handed.

The world's served messages (geometry, fleet, missions) are published once when the world
starts; that one sample can race the world session's discovery of this subscriber. So each
time a service comes alive the recorder also queries the served keys and records what it
has not seen yet: every recording holds each served message exactly once. A sample that is
the same bytes as the one before it on its key (a lockstep publisher repeating a message
that may have been lost) is recorded once too.

Whatever arrives is recorded as sent: a payload that is no shipsim message, or whose stamp
MCAP cannot hold (its times are unsigned 64-bit nanoseconds: NaN, negative, a string, 1e11 s),
gets its receive time as publish time and is counted in health (``unrepresentable_stamps``,
``unstamped``); no payload can stop the recorder.
"""

from __future__ import annotations

import hashlib
import time

from shipsim.common import keys
from shipsim.common.component import LAST, Component
from shipsim.common.mcapfile import Recording
from shipsim.common.ratelimit import RateLimitedLog


class ServedOnce:
    """Remembers the served messages (key, payload digest) already recorded, so a sample
    that comes both as a publication and as a query reply is written once."""

    def __init__(self, run: str):
        geometry, fleet, missions = keys.served_any(run)
        self._exact = {geometry, fleet}
        self._mission_prefix = missions.removesuffix("*")
        self._seen: set[tuple[str, bytes]] = set()

    def is_new(self, key: str, payload: bytes) -> bool:
        """False for a served message already seen; True otherwise (and it is now seen)."""
        if key not in self._exact and not key.startswith(self._mission_prefix):
            return True
        token = (key, hashlib.blake2b(payload, digest_size=16).digest())
        if token in self._seen:
            return False
        self._seen.add(token)
        return True


class Recorder(Component):
    """Parameters: the recording to write into (closed with the component)."""

    name = "recorder"
    delivery = LAST  # an observer: what it is sent goes to the others first

    def __init__(self, recording: Recording) -> None:
        self.rec = recording
        self._last: dict[str, bytes] = {}
        self.repeated = 0
        self.failed = 0

    def start(self, io) -> None:
        self.io = io
        self.served = ServedOnce(io.run)
        io.subscribe_raw(keys.run_all(io.run), self._on_sample)
        io.watch_liveliness(keys.alive_any(io.run), self._on_alive)
        self._failure_log = RateLimitedLog(io.log, 5.0)
        io.set_details(
            lambda: {
                "recorded": self.rec.count,
                "repeated": self.repeated,
                "unrepresentable_stamps": self.rec.unrepresentable_stamps,
                "unstamped": self.rec.unstamped,
                "failed": self.failed,
            }
        )
        io.every(1.0, self.rec.flush)
        io.log.info("recording %s to %s", keys.run_all(io.run), self.rec.path)

    def _on_sample(self, key: str, payload: bytes, encoding: str, message=None) -> None:
        if self._last.get(key) == payload:
            self.repeated += 1
            return
        self._last[key] = payload
        self._add(key, payload, encoding, message)

    def _add(self, key: str, payload: bytes, encoding: str, message=None) -> None:
        # Recording.add takes any payload (an unusable stamp is recorded with its receive
        # time and counted); a bug there must still cost one message, never the recording.
        try:
            if self.served.is_new(key, payload):
                self.rec.add(key, payload, encoding, time.time_ns(), message)
        except OSError:
            raise  # the file itself failed (disk full): a restart writes beside it
        except Exception as exc:
            self.failed += 1
            self._failure_log(f"could not record a message on {key[:200]}: {type(exc).__name__}: {exc}"[:500])

    def _on_alive(self, key: str, alive: bool) -> None:
        if not alive:
            return
        for served in keys.served_any(self.io.run):
            for reply in self.io.query_raw(served, timeout=1.0):
                self._add(*reply)

    def close(self) -> None:
        self.rec.close()
        if hasattr(self, "io"):
            self.io.log.info("%d messages recorded", self.rec.count)
