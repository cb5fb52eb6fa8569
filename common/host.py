"""The host: runs components on one thread, hands their messages over in process, and puts
on Zenoh what leaves the process.

May touch: zenoh, the codec, the key module, logging. No physics, no algorithms.

One :class:`Host` per process. Each component added to it gets a :class:`ComponentIO`, its
whole view of the network. A message one component publishes is encoded once; components of
the same process receive it from the host's queue, decoded from those very bytes (exactly
what the wire would give them: validated, read-only arrays, and one decoded object per
subscriber where a message holds mutable containers); with a Zenoh session
(``zenoh=BusConfig(...)``) the same bytes also go out on the same key to every other process,
and what other processes publish comes in on the components' subscriptions. Without a
session nothing leaves the process and there is no Zenoh at all (``--compose all``).

Every handler, timer and step runs on the thread that calls :meth:`Host.serve`, one after
another in a fixed order (the order of the queue), so a composed lockstep run is
deterministic and needs no locks. Zenoh callbacks only decode, validate and enqueue.
``strict=True`` (lockstep): a component whose handler raises ends the run, named
(:attr:`Host.failure`); otherwise (realtime) the error is counted and logged at a bounded
rate, and the component keeps serving.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import queue
import threading
import time
import typing
from collections import deque
from collections.abc import Callable

import zenoh
import zenoh.ext
from pydantic import BaseModel

from . import codec, keys
from .bus import Counters, HealthReporter, Publisher, Querying, _init_zenoh_log, _open_buses, key_mismatch
from .component import Component, Port, StartFailure  # noqa: F401  (StartFailure: also imported from here)
from .messages import REGISTRY, Message
from .ratelimit import RateLimitedLog
from .stamps import TIME_SERIES, StampGuard, run_origin
from .zenoh_config import BusConfig


def key_matches(pattern: str, key: str) -> bool:
    """Whether the key expression ``pattern`` (``*``: one chunk, ``**``: any number)
    includes the concrete ``key``."""
    return _match(pattern.split("/"), key.split("/"))


def _match(p: list[str], k: list[str]) -> bool:
    if not p:
        return not k
    if p[0] == "**":
        return any(_match(p[1:], k[i:]) for i in range(len(k) + 1))
    return bool(k) and (p[0] == "*" or p[0] == k[0]) and _match(p[1:], k[1:])


_UNSET = object()


def _holds_mutable(model: type[Message]) -> bool:
    """Whether a message type has a field that can be changed in place (a list or a dict):
    such a message is decoded once per subscriber, the others once per publication."""

    def mutable(annotation) -> bool:
        origin = typing.get_origin(annotation)
        if origin in (list, dict, set) or annotation in (list, dict, set):
            return True
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):  # a nested model
            return any(mutable(f.annotation) for f in annotation.model_fields.values())
        return any(mutable(a) for a in typing.get_args(annotation))

    return any(mutable(f.annotation) for f in model.model_fields.values())


_PER_SUBSCRIBER = {m: _holds_mutable(m) for m in REGISTRY.values()}


class ComponentFailure(RuntimeError):
    """A component raised in a strict (lockstep) host: the run cannot go on."""

    def __init__(self, service: str, error: str) -> None:
        super().__init__(f"{service}: {error}")
        self.service = service
        self.error = error


class _Sub:
    __slots__ = ("io", "key", "message_type", "handler", "check", "raw")

    def __init__(self, io, key, message_type, handler, check, raw):
        self.io, self.key, self.message_type, self.handler, self.check, self.raw = (
            io,
            key,
            message_type,
            handler,
            check,
            raw,
        )


class Timer:
    """A periodic call on the host's thread (see :meth:`ComponentIO.every`)."""

    def __init__(self, io: ComponentIO, period: float, fn: Callable[[], None], first: float) -> None:
        self.io, self.period, self.fn, self.next = io, period, fn, first
        self.cancelled = False

    def cancel(self) -> None:
        self.cancelled = True


class RawPublisher:
    """Publishes bytes on one key of any shape (outside ``shipsim/<run>/``: another
    middleware's keys, such as ROS 2's over rmw_zenoh), each with an optional attachment, to
    the network only: no component of this process takes it (use :class:`~.bus.Publisher` for
    shipsim's messages). Without a Zenoh session it is counted and goes nowhere."""

    def __init__(
        self, io: ComponentIO, key: str, *, reliable: bool, block: bool, express: bool, cache: int | None = None
    ) -> None:
        self.key = key
        self._io = io
        self._zenoh = None
        session = io.host.session
        if session is not None:
            options = {
                "congestion_control": zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP,
                "reliability": zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
                "express": express,
            }
            if cache is None:
                self._zenoh = session.declare_publisher(key, **options)
            else:  # late joiners get the last ``cache`` samples (zenoh-ext's advanced publisher),
                # with sample-miss detection by a sporadic heartbeat every 0.5 s (sequence numbers:
                # no timestamping needed), as rmw_zenoh declares a reliable transient-local publisher
                self._zenoh = zenoh.ext.declare_advanced_publisher(
                    session,
                    key,
                    cache=zenoh.ext.CacheConfig(cache),
                    publisher_detection=True,
                    sample_miss_detection=zenoh.ext.MissDetectionConfig(sporadic_heartbeat=0.5),
                    **options,
                )
            io._declared.append(self._zenoh)

    def put(self, payload: bytes, attachment: bytes | None = None) -> None:
        """Publish ``payload`` with ``attachment`` (bytes, or None: none)."""
        if self._zenoh is not None:
            self._zenoh.put(payload, attachment=attachment)
        self._io.counters.add("published")


class ComponentIO(HealthReporter, Querying):
    """A component's whole view of the network: what :class:`~.component.Component` may call.

    Attributes
    ----------
    run : str
        Run id (namespace ``shipsim/<run>/``).
    service : str
        Service name (health, liveliness, lockstep done keys).
    sim_time : float
        Simulation time the component is at, s (the stamp of its health replies).
    ports : list of Port
        Everything it declared.
    """

    def __init__(self, host: Host, component: Component, service: str, log_interval: float) -> None:
        self.host = host
        self.component = component
        self.run = host.run
        self.service = keys.check_id(service, "service name")
        self.counters = Counters()
        self.log = logging.getLogger(f"shipsim.{service}")
        self.reject_log = RateLimitedLog(self.log, log_interval)
        self.sim_time = 0.0
        self.ports: list[Port] = []
        self._init_health(self.run)
        #: Realtime: the stamps of what it receives must be plausible (see :mod:`.stamps`).
        self.guard = StampGuard(origin=run_origin()) if host.realtime else None
        self._declared: list = []
        self._token = None
        host._servers.append((self.health_key, self.health))
        if host.session is not None:
            self._declared.append(host.session.declare_queryable(self.health_key, self._on_health_query))

    # -- liveliness (state and health: HealthReporter) ------------------------------------
    def announce(self) -> None:
        """The component is ready: its liveliness token ``svc/<name>/alive``."""
        if self._token is not None:
            return
        key = keys.alive(self.run, self.service)
        self._token = key
        if self.host.session is not None:
            self._token = self.host.session.liveliness().declare_token(key)
        if self._state == "starting":
            self._state = "ok"
        self.host._liveliness(key, True)

    # -- publish / subscribe -------------------------------------------------------------
    def publisher(
        self, key: str, message_type: type[Message], *, block: bool = True, express: bool = True
    ) -> Publisher:
        """A typed publisher. ``block=True`` (congestion control BLOCK) never drops."""
        self.ports.append(Port("pub", key, message_type))
        pub = Publisher(
            self.host.session, self.counters, key, message_type, block=block, express=express, local=self.host._deliver
        )
        self._declared.append(pub)
        return pub

    def subscribe(
        self,
        key: str,
        message_type: type[Message] | None,
        handler: Callable[[str, Message], None],
        *,
        check: Callable[[str, Message], str | None] | None = None,
    ) -> None:
        """Call ``handler(key, message)`` on the host's thread for every valid message on
        ``key``. ``check(key, message)`` may return a reason to reject an otherwise valid
        message (the wrong vessel id, say): it is then counted as rejected."""
        self.ports.append(Port("sub", key, message_type))
        sub = _Sub(self, key, message_type, handler, check, False)
        self.host._add_sub(sub)
        if self.host.session is not None:
            self._declared.append(
                self.host.session.declare_subscriber(key, self._remote(sub), allowed_origin=zenoh.Locality.REMOTE)
            )

    def subscribe_raw(self, key: str, handler: Callable[[str, bytes, str], None]) -> None:
        """Call ``handler(key, payload, encoding)`` for every sample on ``key``, undecoded (a
        sample published in this process also gives its message: ``handler(key, payload,
        encoding, message)``, so the handler need not read the payload's header again)."""
        self.ports.append(Port("sub", key, None))
        sub = _Sub(self, key, None, handler, None, True)
        self.host._add_sub(sub)
        if self.host.session is not None:
            self._declared.append(
                self.host.session.declare_subscriber(key, self._remote(sub), allowed_origin=zenoh.Locality.REMOTE)
            )

    def raw_publisher(
        self, key: str, *, reliable: bool = True, block: bool = False, express: bool = True, cache: int | None = None
    ) -> RawPublisher:
        """A publisher of bytes with attachments on any key (see :class:`RawPublisher`);
        ``reliable`` and ``block`` (congestion control BLOCK, else DROP) as the key's owner
        wants them; ``cache``: keep the last samples for subscribers that join later."""
        self.ports.append(Port("pub", key, None))
        return RawPublisher(self, key, reliable=reliable, block=block, express=express, cache=cache)

    def subscribe_attached(self, key: str, handler: Callable[[str, bytes, bytes | None], None]) -> None:
        """Call ``handler(key, payload, attachment)`` on the host's thread for every sample
        from the network on ``key`` (any key: another middleware's too), undecoded;
        ``attachment`` is None when the sample has none. Nothing without a session."""
        self.ports.append(Port("sub", key, None))
        if self.host.session is None:
            return
        sub = _Sub(self, key, None, handler, None, True)
        post = self.host._inbox.put

        def on_sample(sample: zenoh.Sample) -> None:
            att = sample.attachment
            post((sub, str(sample.key_expr), (sample.payload.to_bytes(), None if att is None else att.to_bytes())))

        self._declared.append(
            self.host.session.declare_subscriber(key, on_sample, allowed_origin=zenoh.Locality.REMOTE)
        )

    def declare_token(self, key: str) -> None:
        """Declare a liveliness token on any key (another middleware's graph discovery, such
        as ROS 2's ``@ros2_lv/...``) for as long as the component runs; nothing without a
        session."""
        self.ports.append(Port("pub", key, None))
        if self.host.session is not None:
            self._declared.append(self.host.session.liveliness().declare_token(key))

    @property
    def session_id(self) -> str | None:
        """The Zenoh session id in hex (as Zenoh prints it), or None without a session."""
        return None if self.host.session is None else str(self.host.session.info.zid())

    def _remote(self, sub: _Sub) -> Callable[[zenoh.Sample], None]:
        """A Zenoh callback for ``sub``: decode and validate there, enqueue for the host."""
        post = self.host._inbox.put

        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            payload = sample.payload.to_bytes()
            if sub.raw:
                post((sub, key, (payload, str(sample.encoding))))
                return
            msg = self._validate(sub, key, payload)
            if msg is not None:
                post((sub, key, msg))

        return on_sample

    def _validate(self, sub: _Sub, key: str, payload: bytes) -> Message | None:
        """The message ``sub`` receives from ``payload``, or None, counted."""
        try:
            msg = codec.decode(payload, sub.message_type)
        except codec.DecodeError as err:
            self._reject(key, err.reason)
            return None
        return self._accept(sub, key, msg, key_mismatch(key, msg))

    def _accept(self, sub: _Sub, key: str, msg: Message, owner: str | None) -> Message | None:
        """``msg`` (decoded, or a message of this process that cannot be changed in place:
        what its own decode would give, tested for every type) if ``sub`` takes it on ``key``
        (``owner``: :func:`~.bus.key_mismatch` of the two), else None, counted."""
        reason = owner or (sub.check(key, msg) if sub.check else None)
        if reason is None and self.guard is not None and isinstance(msg, TIME_SERIES):
            reason = self.guard.check(key, msg.stamp, time.time())
        if reason:
            self._reject(key, reason)
            return None
        return msg

    def _reject(self, key: str, reason: str) -> None:
        self.counters.error(f"{key}: {reason}")
        self.reject_log(f"rejected payload on {key}: {reason}")

    def serve(self, key: str, message: Message) -> None:
        """Answer queries on ``key`` with ``message`` and publish it once."""
        self.serve_latest(key, lambda: message)
        self.publisher(key, type(message)).put(message)

    def serve_latest(self, key: str, latest: Callable[[], Message | None]) -> None:
        """Answer queries on ``key`` with ``latest()`` when it is not None."""
        self.ports.append(Port("serve", key, None))
        self.host._servers.append((key, latest))
        if self.host.session is None:
            return

        def reply(query: zenoh.Query) -> None:
            try:
                msg = latest()
                if msg is not None:
                    query.reply(key, codec.encode(msg), encoding=zenoh.Encoding(codec.encoding_of(msg)))
            except Exception as exc:  # a query must never take the service down
                self.counters.error(f"reply on {key} failed: {exc}", counter=None)

        self._declared.append(self.host.session.declare_queryable(key, reply))

    def query_raw(self, key: str, timeout: float = 2.0) -> list[tuple[str, bytes, str]]:
        """Replies to a query on ``key``, undecoded ``(key, payload, encoding)``: from the
        components of this process, and (with a session) from the network: for a concrete key
        only when no component here answered it, for a key expression with wildcards always
        (keys answered here are not asked twice)."""
        self.ports.append(Port("query", key, None))
        out = []
        for k, fn in list(self.host._servers):
            if key_matches(key, k):
                try:
                    m = fn()
                    if m is not None:
                        out.append((k, codec.encode(m), codec.encoding_of(m)))
                except Exception as exc:  # a reply must never take the asking component down
                    self.counters.error(f"local reply on {k} failed: {type(exc).__name__}: {exc}", counter=None)
        if self.host.session is None or (out and "*" not in key):
            return out
        here = {k for k, _, _ in out}
        for reply in self.host.session.get(key, target=zenoh.QueryTarget.ALL, timeout=timeout):
            if reply.ok is not None and str(reply.ok.key_expr) not in here:
                out.append((str(reply.ok.key_expr), reply.ok.payload.to_bytes(), str(reply.ok.encoding)))
        return out

    def query_until(self, key: str, message_type: type[Message], timeout: float, stop: threading.Event | None = None):
        """Query ``key`` until a valid reply comes (a component that starts before the one
        that serves it waits here); None if the host is stopped or ``timeout`` s pass."""
        stop = stop or self.host.stop
        deadline = time.monotonic() + timeout
        while not stop.is_set() and time.monotonic() < deadline:
            replies = self.query(key, message_type, timeout=1.0)
            if replies:
                return replies[0]
            if self.host.session is None:
                return None  # nobody else can answer later
            stop.wait(0.2)
        return None

    def watch_liveliness(self, key: str, handler: Callable[[str, bool], None]) -> None:
        """Call ``handler(key, alive)`` as liveliness tokens under ``key`` appear and vanish
        (tokens already alive are reported at once)."""
        self.ports.append(Port("sub", key, None))
        self.host._watchers.append((key, self, handler))
        for token in list(self.host._alive):
            if key_matches(key, token):
                self.host._local.append((self._liveliness_sub(handler), token, True))
        if self.host.session is not None:
            post, sub = self.host._inbox.put, self._liveliness_sub(handler)

            def on_sample(sample: zenoh.Sample) -> None:
                post((sub, str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

            self._declared.append(self.host.session.liveliness().declare_subscriber(key, on_sample, history=True))

    def _liveliness_sub(self, handler) -> _Sub:
        return _Sub(self, "", None, handler, None, False)

    # -- time ----------------------------------------------------------------------------
    def now(self) -> float:
        """Wall-clock time, s (monotonic)."""
        return time.monotonic()

    def every(self, period: float, fn: Callable[[], None], first: float | None = None) -> Timer:
        """Call ``fn()`` every ``period`` s from ``first`` (default: now) on the host's thread;
        a call late by several periods is made once and the next one is the next deadline
        still ahead (catch-up without bursts)."""
        timer = Timer(self, period, fn, time.monotonic() if first is None else first)
        self.host._add_timer(timer)
        return timer

    def finish(self, status: int = 0, reason: str = "") -> None:
        """Stop the host (the lockstep clock at the end of a run)."""
        self.host.finish(status, reason)

    def close(self) -> None:
        items = (
            [self._token] if self._token is not None and not isinstance(self._token, str) else []
        ) + self._declared[::-1]
        for item in items:
            try:
                item.undeclare()
            except Exception:
                pass
        self._declared.clear()
        if self._token is not None:
            self.host._liveliness(keys.alive(self.run, self.service), False)
            self._token = None


class Host:
    """Runs components on one thread (see the module docstring).

    Parameters
    ----------
    run : str
        Run id.
    zenoh : BusConfig, optional
        Join the Zenoh network with this configuration; None: the process is on its own.
    strict : bool
        A component that raises ends the run (lockstep); else it is counted (realtime).
    realtime : bool
        Reject received messages whose stamps are implausible for a run paced by the wall
        clock (:mod:`.stamps`): going backward for their key, or far ahead of the run.
    log_interval : float
        Minimum time between two logged rejections per component, s.
    """

    def __init__(
        self,
        run: str,
        zenoh: BusConfig | None = None,
        *,
        strict: bool = True,
        log_interval: float = 5.0,
        stop: threading.Event | None = None,
        realtime: bool = False,
    ) -> None:
        self.run = keys.check_id(run, "run id")
        #: Set (by a signal, say) to stop :meth:`serve` and any wait at start.
        self.stop = stop or threading.Event()
        self.strict = strict
        self.realtime = realtime
        self.log_interval = log_interval
        self.components: dict[str, ComponentIO] = {}
        self.failure: ComponentFailure | None = None
        self.status: int | None = None
        self.reason = ""
        self._subs: list[_Sub] = []
        self._match: dict[str, list[_Sub]] = {}
        self._servers: list[tuple[str, Callable[[], Message | None]]] = []
        self._watchers: list[tuple[str, ComponentIO, Callable]] = []
        self._alive: set[str] = set()
        self._local: deque = deque()
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._timers: list = []
        self._timer_seq = itertools.count()
        self._closed = False
        self.session = None
        if zenoh is not None:
            _init_zenoh_log()
            self.session = _open(zenoh)
            _open_buses.add(self)

    def add(self, component: Component, name: str | None = None) -> ComponentIO:
        """Start ``component`` under ``name`` (default: its own) and announce it."""
        service = name or component.name
        if service in self.components:
            raise ValueError(f"two components named {service!r} in one host")
        io = ComponentIO(self, component, service, self.log_interval)
        self.components[io.service] = io
        component.start(io)
        io.announce()
        return io

    # -- delivery ------------------------------------------------------------------------
    def _add_sub(self, sub: _Sub) -> None:
        self._subs.append(sub)
        self._match.clear()

    def _deliver(self, key: str, message: Message, payload: bytes, encoding: str) -> None:
        subs = self._match.get(key)
        if subs is None:
            # the components whose outputs others wait for first (Component.delivery: the
            # LiDAR's scan, say, which an autonomy in another process needs), observers last
            subs = self._match[key] = sorted(
                (s for s in self._subs if key_matches(s.key, key)), key=lambda s: s.io.component.delivery
            )
        # A message that cannot be changed in place (frozen, read-only arrays that its model
        # copied at construction) is what its own decode would give (tested for every type):
        # every subscriber of its type gets it as it is; the others decode the bytes.
        immutable = not _PER_SUBSCRIBER.get(type(message), True)
        local = self._local
        owner = _UNSET  # why the message cannot be on this key (None: it can), asked once for all
        for sub in subs:
            if sub.raw:
                local.append((sub, key, (payload, encoding, message)))
                continue
            if immutable and (sub.message_type is None or sub.message_type is type(message)):
                if owner is _UNSET:
                    owner = key_mismatch(key, message)
                msg = sub.io._accept(sub, key, message, owner)
            else:
                msg = sub.io._validate(sub, key, payload)
            if msg is not None:
                local.append((sub, key, msg))

    def _liveliness(self, key: str, alive: bool) -> None:
        (self._alive.add if alive else self._alive.discard)(key)
        for pattern, io, handler in self._watchers:
            if key_matches(pattern, key):
                self._local.append((io._liveliness_sub(handler), key, alive))

    def _call(self, item) -> None:
        sub, key, arg = item
        io = sub.io
        try:
            if sub.raw:
                sub.handler(key, *arg)
            else:
                if sub.key:  # a message, not a liveliness change
                    io.counters.count_received()
                sub.handler(key, arg)
        except Exception as exc:
            self._failed(io, exc, f"handler for {key or 'liveliness'}")

    def _failed(self, io: ComponentIO, exc: Exception, where: str) -> None:
        text = f"{where} failed: {type(exc).__name__}: {exc}"
        if self.strict:
            if self.failure is None:
                io.log.exception("%s", text)
                self.failure = ComponentFailure(io.service, text)
                self.finish(3, f"component {io.service} raised: {text}")
            return
        io.counters.error(text, counter=None)
        io.reject_log(text)

    # -- timers --------------------------------------------------------------------------
    def _add_timer(self, timer: Timer) -> None:
        heapq.heappush(self._timers, (timer.next, next(self._timer_seq), timer))

    def _fire_timers(self, now: float) -> bool:
        fired = False
        while self._timers and self._timers[0][0] <= now and self.status is None:
            _, _, timer = heapq.heappop(self._timers)
            if timer.cancelled:
                continue
            fired = True
            timer.next += timer.period * (int((now - timer.next) / timer.period) + 1)
            self._add_timer(timer)
            try:
                timer.fn()
            except Exception as exc:
                self._failed(timer.io, exc, "timer")
        return fired

    # -- the loop ------------------------------------------------------------------------
    def finish(self, status: int = 0, reason: str = "") -> None:
        """End :meth:`serve` after the current call (the first status given wins)."""
        if self.status is None:
            self.status, self.reason = status, reason

    def serve(self, poll: float = 0.2) -> int:
        """Deliver messages and fire timers until :meth:`finish` or :attr:`stop`; the status."""
        local, inbox, stop = self._local, self._inbox, self.stop
        while self.status is None:
            if local:
                if stop.is_set():  # a composed lockstep run always has work in hand: look at each call
                    break
                self._call(local.popleft())
                continue
            try:
                self._call(inbox.get_nowait())
                continue
            except queue.Empty:
                pass
            if stop.is_set():
                break
            now = time.monotonic()
            if self._timers and self._fire_timers(now):
                continue
            wait = poll if not self._timers else max(0.0, min(poll, self._timers[0][0] - now))
            try:
                self._call(inbox.get(timeout=wait))
            except queue.Empty:
                pass
        return self.status if self.status is not None else 0

    def drain(self, seconds: float) -> None:
        """Deliver what still comes in for ``seconds`` (the recorder, after a stop, takes the
        samples still in flight); no timers."""
        deadline = time.monotonic() + seconds
        while True:
            while self._local:
                self._call(self._local.popleft())
            left = deadline - time.monotonic()
            if left <= 0:
                return
            try:
                self._call(self._inbox.get(timeout=left))
            except queue.Empty:
                return

    def drain_queued(self, seconds: float) -> int:
        """Deliver what is already queued, for at most ``seconds``, without waiting for more
        (a viewer that fell behind draws what it has); no timers. Returns how many queued
        items were left undelivered."""
        deadline = time.monotonic() + seconds
        while True:
            while self._local and time.monotonic() < deadline:
                self._call(self._local.popleft())
            if time.monotonic() >= deadline:
                return len(self._local) + self._inbox.qsize()
            try:
                self._call(self._inbox.get_nowait())
            except queue.Empty:
                if not self._local:
                    return 0

    def close(self) -> None:
        """Close every component and the session (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for io in reversed(list(self.components.values())):
            io.close()
            try:
                io.component.close()
            except Exception as exc:
                io.log.error("closing failed: %s", exc)
        if self.session is not None:
            self.session.close()
            _open_buses.discard(self)

    def __enter__(self) -> Host:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _open(config: BusConfig):
    return zenoh.open(config.build())
