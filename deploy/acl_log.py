"""Denied operations of a router's access control, reported at a bounded rate.

May touch: nothing but strings and the logger it is given (the router feeds it lines).

Zenoh (1.10) has no counter or callback for access-control decisions: it traces them, in
its ``zenoh::net::routing::interceptor::access_control`` module at TRACE level only, one
line per decision of every message, allowed or denied (source: zenoh's
``zenoh/src/net/routing/interceptor/access_control.rs``; checked against eclipse-zenoh
1.10.2 here). Lines look like (ANSI colours stripped)::

    <time> TRACE rx-1 ThreadId(09) zenoh::net::routing::interceptor::access_control: \
ACL (ingress): caching permissions for `shipsim/r/svc/autonomy/alive` ...
    ... access_control: <zid> on Interface(lo)+Username(viewer)+Transport(Tcp)+<zid> \
is unauthorized to Declare/Undeclare Liveliness Token (ingress) on shipsim/r/svc/autonomy/alive
    ... access_control: Using cached result: <zid> is unauthorized to Liveliness Token \
(ingress) on shipsim/r/svc/autonomy/alive
    ... access_control: <zid> on Interface(lo)+Username(viewer)+... is unauthorized to \
Put (ingress) on shipsim/r/vessel/own/cmd

When zenoh first sees a key expression it evaluates *every* kind of message on it at once
("caching permissions"): those lines name operations nobody attempted, so they are not
denials. The decisions that follow for real messages either use that cache ("Using cached
result") or, for a key never declared, evaluate the one operation. A flood of denied
messages is one line each: :class:`DenialReport` turns them into at most one log line per
interval, naming who (user name), what and where, with counts.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from collections import Counter
from dataclasses import dataclass

#: The tracing target (module path) of zenoh's access control.
ACL_TARGET = "zenoh::net::routing::interceptor::access_control"
#: A zenoh log filter (RUST_LOG syntax) that keeps errors and turns on access-control decisions.
ACL_LOG_FILTER = f"error,{ACL_TARGET}=trace"

_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_THREAD = re.compile(r"ThreadId\((\d+)\)")
_CACHING = re.compile(r"ACL \((?:ingress|egress)\): caching permissions for `(?P<key>[^`]*)`")
_DECISION = re.compile(
    r"access_control: (?P<cached>Using cached result: )?(?P<zid>[0-9a-f]+)"
    r"(?: on (?P<subject>\S+))? is (?P<verdict>un)?authorized to (?P<op>.+?) on (?P<key>\S+)\s*$"
)
_USER = re.compile(r"Username\(([^)]*)\)")


@dataclass(frozen=True)
class Denial:
    """One denied operation: who (user name, or the Zenoh id when it has none), what, where."""

    who: str
    operation: str
    key: str


class DenialParser:
    """Turns zenoh's access-control trace lines into :class:`Denial` events (one per denied
    message), leaving out the permission-cache evaluations. Feed it every line."""

    def __init__(self, max_sessions: int = 10_000) -> None:
        self._batch: dict[str, str] = {}  # thread -> key whose permissions are being cached
        self._users: dict[str, str] = {}  # zid -> user name
        self._max = max_sessions

    def feed(self, line: str) -> Denial | None:
        line = _ANSI.sub("", line)
        if ACL_TARGET not in line:
            return None
        thread = m.group(1) if (m := _THREAD.search(line)) else ""
        if c := _CACHING.search(line):
            self._batch[thread] = c.group("key")
            return None
        d = _DECISION.search(line)
        if d is None:
            return None
        if d.group("subject") and (u := _USER.search(d.group("subject"))):
            if len(self._users) < self._max or d.group("zid") in self._users:
                self._users[d.group("zid")] = u.group(1)
        if d.group("cached"):
            self._batch.pop(thread, None)  # the cache is built: what follows are real decisions
        elif self._batch.get(thread) == d.group("key"):
            return None  # evaluated while caching, not attempted
        else:
            self._batch.pop(thread, None)
        if not d.group("verdict"):
            return None
        who = self._users.get(d.group("zid"), d.group("zid"))
        return Denial(who, d.group("op"), d.group("key"))


class DenialReport:
    """Logs denials at a bounded rate: the first at once, then at most one summary line per
    ``interval`` seconds with the count of each (who, operation, key), the most frequent
    first (at most ``top`` named, the rest counted)."""

    def __init__(self, logger: logging.Logger, interval: float = 10.0, top: int = 5, clock=time.monotonic) -> None:
        self.logger = logger
        self.interval = interval
        self.top = top
        self._clock = clock
        self._last = -float("inf")
        self._pending: Counter[Denial] = Counter()
        self._lock = threading.Lock()
        #: Denials seen so far.
        self.total = 0

    def add(self, denial: Denial) -> None:
        with self._lock:
            self.total += 1
            if len(self._pending) < 10_000 or denial in self._pending:  # bounded memory
                self._pending[denial] += 1
        self.flush(force=False)

    def flush(self, force: bool = False) -> None:
        """Log what is pending if ``interval`` has passed since the last line (or ``force``)."""
        with self._lock:
            now = self._clock()
            if not self._pending or (not force and now - self._last < self.interval):
                return
            n, kinds = sum(self._pending.values()), len(self._pending)
            top = self._pending.most_common(self.top)
            self._pending.clear()
            self._last = now
        named = "; ".join(f"{d.who}: {d.operation} on {d.key} x{c}" for d, c in top)
        more = f"; and {kinds - self.top} more kinds" if kinds > self.top else ""
        self.logger.warning("access control denied %d operation%s: %s%s", n, "" if n == 1 else "s", named, more)


def relevant(line: str) -> bool:
    """Whether a zenoh log line can matter to :class:`DenialParser` (a cheap test that lets
    the allowed decisions of every message through unparsed)."""
    return ACL_TARGET in line and ("unauthorized" in line or "caching permissions" in line or "Username(" in line)
