"""The shipsim bus: a Zenoh session with typed publishers and subscribers and a health endpoint.

May touch: zenoh, the codec, the key module, logging. No physics, no algorithms.

One :class:`Bus` per service process. It opens the session in the process that uses it
(never across fork), declares the service's health queryable at once and its liveliness
token when the service calls :meth:`Bus.announce` (after its subscribers exist, so whoever
sees the token can rely on them). Typed subscribers decode and validate every payload; a
payload that fails is counted, logged at a bounded rate and dropped, and the subscriber
keeps serving; so is a valid message on the key of another vessel or service
(:func:`key_mismatch`). :meth:`Bus.close` undeclares everything and closes the session: call it (or
use the bus as a context manager) so that the interpreter never hangs at exit.
"""

from __future__ import annotations

import atexit
import logging
import math
import os
import queue
import threading
import time
import weakref
from collections.abc import Callable
from typing import Generic, TypeVar

import zenoh

from . import codec, keys
from .messages import Health, Message
from .ratelimit import RateLimitedLog
from .stamps import TIME_SERIES
from .zenoh_config import BusConfig

M = TypeVar("M", bound=Message)

_log_init = threading.Lock()
_log_done = False
#: Buses still open; closed at interpreter exit so a forgotten close() cannot hang it.
_open_buses: weakref.WeakSet = weakref.WeakSet()


def _close_open_buses() -> None:
    for bus in list(_open_buses):
        bus.close()


# zenoh-python runs callbacks on non-daemon Python threads, and the interpreter joins those
# *before* plain atexit hooks run: a session left open would hang the exit forever. The
# threading module's own pre-join hook (used by concurrent.futures for the same reason)
# runs early enough; fall back to atexit where it does not exist.
_register_early_exit = getattr(threading, "_register_atexit", atexit.register)
_register_early_exit(_close_open_buses)


def _init_zenoh_log() -> None:
    global _log_done
    with _log_init:
        if not _log_done:
            zenoh.init_log_from_env_or("error")
            _log_done = True


class Counters:
    """Thread-safe message counters of one service (reported by its health queryable)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.received = 0
        self.rejected = 0
        self.published = 0
        self.dropped = 0
        self.last_error = ""

    def add(self, name: str, n: int = 1) -> None:
        with self._lock:
            setattr(self, name, getattr(self, name) + n)

    def count_received(self) -> None:
        """One more message received, by the one thread that counts them (a host's: no lock;
        the other counters are changed under the lock, from any thread)."""
        self.received += 1

    def count_published(self) -> None:
        """One more message published, by the one thread that publishes (a host's)."""
        self.published += 1

    def error(self, message: str, counter: str | None = "rejected") -> None:
        with self._lock:
            if counter:
                setattr(self, counter, getattr(self, counter) + 1)
            self.last_error = message[:2000]

    def snapshot(self) -> dict:
        with self._lock:
            return dict(
                received=self.received,
                rejected=self.rejected,
                published=self.published,
                dropped=self.dropped,
                last_error=self.last_error,
            )


def key_mismatch(key: str, msg: Message) -> str | None:
    """Why a valid message cannot be on ``key``, or None: on a key that names a vessel
    (``vessel/<vid>/...``, ``mission/<vid>``) or a service (``svc/<name>/...``,
    ``clock/done/<name>``) the message must name the same one. Every typed subscription and
    query applies it, so a message of vessel ``intruder`` on ``vessel/own/state`` is
    rejected and counted like any malformed payload (it used to reach a handler that had
    no check, which failed on it uncounted)."""
    owner = keys.owner_of_key(key)
    if owner is None:
        return None
    what, name = owner
    got = getattr(msg, "vessel_id" if what == "vessel" else "service", None)
    if got is None or got == name:
        return None
    return f"message of {what} {got!r} on the key of {name!r}"


class HealthReporter:
    """The health of one service or component (its state, counters, service details) and
    the reply to its health queryable; shared by :class:`Bus` and the host's
    ``ComponentIO``. Needs ``service``, ``counters`` and ``sim_time``; call
    :meth:`_init_health` first."""

    def _init_health(self, run: str) -> None:
        self._state = "starting"
        self._details: Callable[[], dict] = dict
        self._started = time.monotonic()
        #: ``svc/<name>/health``: the key of its health queryable.
        self.health_key = keys.health(run, self.service)

    def set_state(self, state: str) -> None:
        """Set the state reported by health (``ok``, ``degraded``, ``failsafe``, ...)."""
        self._state = state

    def set_details(self, details: Callable[[], dict]) -> None:
        """A function returning service-specific counters and flags for health."""
        self._details = details

    def health(self) -> Health:
        """The current health message (a float detail that is not finite, such as a clearance
        of +inf with nothing around, goes as its text: Health carries no inf)."""
        c = self.counters.snapshot()
        details = {
            str(k)[:100]: (str(v) if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in list(self._details().items())[:4096]
        }
        return Health(
            stamp=max(0.0, float(self.sim_time)),
            service=self.service,
            state=self._state,
            pid=os.getpid(),
            uptime=time.monotonic() - self._started,
            details=details,
            **c,
        )

    def _on_health_query(self, query: zenoh.Query) -> None:
        try:
            query.reply(
                self.health_key, codec.encode(self.health()), encoding=zenoh.Encoding(codec.encoding_of(Health))
            )
        except Exception as exc:  # a health reply must never take the service down
            self.counters.error(f"health reply failed: {exc}", counter=None)


class Querying:
    """Typed queries over a ``query_raw(key, timeout)`` (shared by :class:`Bus` and the host's
    ``ComponentIO``; needs ``counters``)."""

    def query(self, key: str, message_type: type[M] | None, timeout: float = 2.0) -> list[M]:
        """Query ``key``: the valid replies (invalid ones are counted as rejected)."""
        out: list[M] = []
        for reply_key, payload, _ in self.query_raw(key, timeout):
            try:
                msg = codec.decode(payload, message_type)
                reason = key_mismatch(reply_key, msg)
                if reason:
                    raise codec.DecodeError(reason, msg.SCHEMA)
                out.append(msg)
            except codec.DecodeError as err:
                self.counters.error(f"reply on {key}: {err.reason}")
        return out


class Publisher(Generic[M]):
    """Publishes messages of one type on one key, with the message's encoding declared: on the
    Zenoh session, if there is one, and, for a component host, to the components of its own
    process (``local``), which the session then does not send it to again.

    Parameters
    ----------
    session : zenoh.Session or None
        Where it goes beyond the process; None: a composed run without the network.
    counters : Counters
        Counts every message published.
    key : str
        The key it publishes on.
    message_type : type of Message
        The one type it publishes (another is a TypeError).
    block, express : bool
        Congestion control BLOCK (never drop) rather than DROP; no batching.
    local : callable, optional
        ``local(key, message, payload, encoding)`` hands each message to the process's own
        subscribers (:meth:`~.host.Host._deliver`), on the one thread that publishes.
    """

    def __init__(
        self,
        session,
        counters: Counters,
        key: str,
        message_type: type[M],
        *,
        block: bool,
        express: bool,
        local: Callable[[str, M, bytes, str], None] | None = None,
    ) -> None:
        self.key = key
        self.message_type = message_type
        self._counters = counters
        self._local = local
        self._seq = 0
        self._encoding = codec.encoding_of(message_type)
        self._zenoh = None
        if session is not None:
            options = {}
            if local is not None:  # the process's own subscribers have it already
                options["allowed_destination"] = zenoh.Locality.REMOTE
            self._zenoh = session.declare_publisher(
                key,
                encoding=zenoh.Encoding(self._encoding),
                congestion_control=zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP,
                express=express,
                **options,
            )

    def next_seq(self) -> int:
        """The sequence number for the next message (0, 1, 2, ...)."""
        seq, self._seq = self._seq, self._seq + 1
        return seq

    def put(self, message: M) -> None:
        """Encode and publish ``message`` (it must be of this publisher's type)."""
        if type(message) is not self.message_type:
            raise TypeError(f"{self.key} publishes {self.message_type.__name__}, got {type(message).__name__}")
        payload = codec.encode(message)
        if self._zenoh is not None:
            self._zenoh.put(payload)
        if self._local is None:
            self._counters.add("published")  # a Bus's publishers may be used from any thread
        else:
            self._counters.count_published()  # a host's publish on its one thread
            self._local(self.key, message, payload, self._encoding)

    def undeclare(self) -> None:
        if self._zenoh is not None:
            self._zenoh.undeclare()


class MessageQueue(Generic[M]):
    """Decoded messages of a subscription, consumed by the service's own thread."""

    def __init__(self, maxsize: int) -> None:
        self._q: queue.Queue = queue.Queue(maxsize)

    def _offer(self, item) -> bool:
        try:
            self._q.put_nowait(item)
            return True
        except queue.Full:
            return False

    def get(self, timeout: float | None = None) -> tuple[str, M] | None:
        """The next ``(key, message)``, or None after ``timeout`` seconds."""
        try:
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def qsize(self) -> int:
        return self._q.qsize()


class Bus(HealthReporter, Querying):
    """A service's connection to the shipsim network.

    Parameters
    ----------
    service : str
        Service name (an id: ``[A-Za-z0-9_-]+``); keys its health and liveliness.
    run : str
        Run id: the namespace ``shipsim/<run>/``.
    config : BusConfig, optional
        How to join the network (default: a loopback peer with no endpoints).
    log_interval : float
        Minimum time between two logged rejections, s.
    """

    def __init__(self, service: str, run: str, config: BusConfig | None = None, *, log_interval: float = 5.0) -> None:
        self.service = keys.check_id(service, "service name")
        self.run = keys.check_id(run, "run id")
        self.counters = Counters()
        self.log = logging.getLogger(f"shipsim.{service}")
        self._reject_log = RateLimitedLog(self.log, log_interval)
        #: Simulation time the service is at, s (the stamp of its health replies).
        self.sim_time = 0.0
        self._init_health(run)
        self._declared: list = []
        self._token = None
        self._closed = False
        _init_zenoh_log()
        self.session = zenoh.open((config or BusConfig()).build())
        _open_buses.add(self)
        self._declared.append(self.session.declare_queryable(self.health_key, self._on_health_query))

    # -- liveliness (state and health: HealthReporter) ------------------------------------
    def announce(self) -> None:
        """Declare the liveliness token ``svc/<name>/alive``: the service is ready."""
        if self._token is None:
            self._token = self.session.liveliness().declare_token(keys.alive(self.run, self.service))
            if self._state == "starting":
                self._state = "ok"

    # -- publish / subscribe -------------------------------------------------------------
    def publisher(self, key: str, message_type: type[M], *, block: bool = True, express: bool = True) -> Publisher[M]:
        """A typed publisher. ``block=True`` (congestion control BLOCK) never drops."""
        pub = Publisher(self.session, self.counters, key, message_type, block=block, express=express)
        self._declared.append(pub)
        return pub

    def _decoder(
        self,
        message_type: type[M] | None,
        check: Callable[[str, M], str | None] | None,
        deliver: Callable[[str, M], None],
        guard=None,
    ) -> Callable[[zenoh.Sample], None]:
        lock = threading.Lock()  # a guard is shared by callbacks on several Zenoh threads

        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            try:
                msg = codec.decode(sample.payload.to_bytes(), message_type)
                reason = key_mismatch(key, msg) or (check(key, msg) if check else None)
                if reason is None and guard is not None and isinstance(msg, TIME_SERIES):
                    with lock:
                        reason = guard.check(key, msg.stamp, time.time())
                if reason:
                    raise codec.DecodeError(reason, msg.SCHEMA)
            except codec.DecodeError as err:
                self.counters.error(f"{key}: {err.reason}")
                self._reject_log(f"rejected payload on {key}: {err.reason}")
                return
            self.counters.add("received")
            try:
                deliver(key, msg)
            except Exception as exc:  # a handler bug must not kill the Zenoh thread
                self.counters.error(f"handler for {key} failed: {type(exc).__name__}: {exc}", counter=None)
                self._reject_log(f"handler for {key} failed: {type(exc).__name__}: {exc}")

        return on_sample

    def subscribe(
        self,
        key: str,
        message_type: type[M] | None,
        handler: Callable[[str, M], None],
        *,
        check: Callable[[str, M], str | None] | None = None,
        guard=None,
    ):
        """Call ``handler(key, message)`` for every valid message on ``key``.

        The handler runs on a Zenoh thread: it must be quick and must not call the Zenoh
        API (hand work to a queue, or use :meth:`subscribe_queue`). ``check`` may return a
        reason to reject an otherwise valid message (e.g. the wrong vessel id).
        ``message_type`` None accepts any registered message; ``check(key, message)`` runs
        after validation. ``guard``: a :class:`~.stamps.StampGuard` (realtime) that rejects
        a message whose stamp is implausible (shared by the subscriptions given it).
        """
        sub = self.session.declare_subscriber(key, self._decoder(message_type, check, handler, guard))
        self._declared.append(sub)
        return sub

    def subscribe_raw(self, key: str, handler: Callable[[str, bytes, str], None]):
        """Call ``handler(key, payload, encoding)`` for every sample on ``key``, undecoded
        (the recorder keeps messages as sent). Same rules as :meth:`subscribe`."""

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                handler(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))
                self.counters.add("received")
            except Exception as exc:
                self.counters.error(f"raw handler for {key} failed: {type(exc).__name__}: {exc}", counter=None)

        sub = self.session.declare_subscriber(key, on_sample)
        self._declared.append(sub)
        return sub

    def subscribe_queue(
        self,
        key: str,
        message_type: type[M] | None,
        *,
        maxsize: int = 100_000,
        check: Callable[[str, M], str | None] | None = None,
    ) -> MessageQueue[M]:
        """Valid messages on ``key`` as a :class:`MessageQueue` (drops counted when full)."""
        q: MessageQueue[M] = MessageQueue(maxsize)

        def deliver(k: str, msg: M) -> None:
            if not q._offer((k, msg)):
                self.counters.add("dropped")

        self.subscribe(key, message_type, deliver, check=check)
        return q

    def watch_liveliness(self, key: str, handler: Callable[[str, bool], None]):
        """Call ``handler(key, alive)`` as liveliness tokens under ``key`` appear and vanish
        (history included: tokens already alive are reported at once)."""

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                handler(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
            except Exception as exc:
                self.counters.error(f"liveliness handler failed: {exc}", counter=None)

        sub = self.session.liveliness().declare_subscriber(key, on_sample, history=True)
        self._declared.append(sub)
        return sub

    def serve(self, key: str, message: Message) -> None:
        """Answer queries on ``key`` with ``message`` (e.g. the world's geometry), and
        publish it once for whoever already listens."""
        payload = codec.encode(message)
        encoding = zenoh.Encoding(codec.encoding_of(message))

        def reply(query: zenoh.Query) -> None:
            try:
                query.reply(key, payload, encoding=encoding)
            except Exception as exc:  # a query must never take the service down
                self.counters.error(f"reply on {key} failed: {exc}", counter=None)

        self._declared.append(self.session.declare_queryable(key, reply))
        self.publisher(key, type(message)).put(message)

    def serve_latest(self, key: str, latest: Callable[[], Message | None]) -> None:
        """Answer queries on ``key`` with ``latest()`` when it is not None (e.g. the world
        keeping each vessel's last state, so that a restarted dynamics resumes from it)."""

        def reply(query: zenoh.Query) -> None:
            try:
                msg = latest()
                if msg is not None:
                    query.reply(key, codec.encode(msg), encoding=zenoh.Encoding(codec.encoding_of(msg)))
            except Exception as exc:  # a query must never take the service down
                self.counters.error(f"reply on {key} failed: {exc}", counter=None)

        self._declared.append(self.session.declare_queryable(key, reply))

    def query_raw(self, key: str, timeout: float = 2.0) -> list[tuple[str, bytes, str]]:
        """Query ``key`` and return the replies undecoded as ``(key, payload, encoding)``."""
        out = []
        for reply in self.session.get(key, target=zenoh.QueryTarget.ALL, timeout=timeout):
            if reply.ok is not None:
                out.append((str(reply.ok.key_expr), reply.ok.payload.to_bytes(), str(reply.ok.encoding)))
        return out

    def query_until(self, key: str, message_type: type[M], stop: threading.Event, timeout: float) -> M | None:
        """Query ``key`` until a valid reply comes (a service that starts before the one
        that serves it waits here); None if ``stop`` is set or ``timeout`` seconds pass."""
        deadline = time.monotonic() + timeout
        while not stop.is_set() and time.monotonic() < deadline:
            replies = self.query(key, message_type, timeout=1.0)
            if replies:
                return replies[0]
            stop.wait(0.2)
        return None

    # -- lifetime ------------------------------------------------------------------------
    def close(self) -> None:
        """Undeclare everything and close the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        items = ([self._token] if self._token is not None else []) + self._declared[::-1]
        for item in items:
            try:
                item.undeclare()
            except Exception:
                pass
        self._declared.clear()
        self.session.close()
        _open_buses.discard(self)

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
