"""Components: a service as a class that declares its ports and reacts to messages, ticks and timers.

May touch: the message types and the key module. No transport: a
:class:`~shipsim.common.host.Host` delivers, alone in its process on a Zenoh session or
composed with other components in one process (docs/components.md).

A component implements :meth:`Component.start`, where it declares through its
:class:`~shipsim.common.host.ComponentIO` what it publishes, subscribes to and serves, and
asks for what it needs at start (the world's fleet, say). From then on it only reacts: a
handler per subscription, timers in realtime, and in lockstep a :class:`LockstepDriver`
that runs its step function for each step whose inputs are in. Every call into a component
comes from one thread, so a component needs no locks.

Lockstep, event by event (docs/concepts/lockstep.md describes the protocol itself): a
tick grants steps k .. ``through``; a component's step k runs as soon as its inputs stamped
t_k are in (``ready``), and once it has done the tick's last step it publishes StepDone for
it. A *gated* component (the dynamics: the only one that makes new time) runs step k only
when a tick has granted it; the others follow their stamped inputs, so they can never run
ahead of what was granted. A final tick names the run's last step: nothing runs past it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from . import keys
from .messages import Message, StepDone, Tick

if TYPE_CHECKING:  # the host imports this module
    from .host import ComponentIO


def for_vessel(vessel_id: str) -> Callable[[str, Message], str | None]:
    """A subscription ``check`` rejecting messages whose vessel id is not ``vessel_id``."""

    def check(key: str, msg: Message) -> str | None:
        got = getattr(msg, "vessel_id", vessel_id)
        return None if got == vessel_id else f"message of vessel {got!r} on the key of {vessel_id!r}"

    return check


def vessel_of_the_key(key: str, msg: Message) -> str | None:
    """A ``check`` for wildcard subscriptions (``vessel/*/state``): the message's vessel id
    must be the one in its key."""
    want = keys.vessel_of_key(key)
    got = getattr(msg, "vessel_id", None)
    return None if got == want else f"message of vessel {got!r} on the key of {want!r}"


class Port(NamedTuple):
    """One declared input or output of a component."""

    direction: str
    """``sub``, ``pub``, ``serve`` (queryable) or ``query``."""
    key: str
    """Key expression."""
    message_type: type[Message] | None
    """Message type (None: any registered message, or raw bytes)."""


class StartFailure(RuntimeError):
    """A component cannot start (what it needs never came): the message says why."""

    def __init__(self, message: str, status: int = 3) -> None:
        super().__init__(message)
        self.status = status


#: :attr:`Component.delivery` values.
FIRST, LAST = 0, 2


class Component:
    """Base class of every service component.

    Subclasses set :attr:`name` (the default service name) and implement :meth:`start`.
    """

    #: Default service name: health, liveliness and lockstep done keys.
    name: str = ""
    #: When a message published in its process reaches it, among the components subscribed
    #: to the key: lower first, equal ones in the order they were added. What the order
    #: changes is only when a component's outputs go out (lockstep results never depend on
    #: it): a component whose outputs another process waits for goes first (the LiDAR:
    #: :data:`FIRST`), an observer that publishes nothing others wait for last (the
    #: recorder: :data:`LAST`).
    delivery: int = 1

    def start(self, io: ComponentIO) -> None:
        """Declare publishers, subscriptions and queryables on ``io``; take what is needed
        at start (queries). Called once, before any message is delivered."""
        raise NotImplementedError

    def close(self) -> None:
        """Release what the component holds (files); called once when its host stops."""


class LockstepDriver:
    """Runs a component's step function once per lockstep step, as its inputs come.

    Parameters
    ----------
    io : ComponentIO
        The component's IO (its service name is the participant name).
    ready : callable
        ``ready(t, k)``: True when every input of step k (time t, s) is in.
    step : callable
        ``step(t, k)``: compute and publish step k.
    gated : bool
        Run step k only once a tick has granted it (the dynamics). Other components follow
        their stamped inputs, which exist only for granted steps.
    """

    def __init__(
        self,
        io: ComponentIO,
        ready: Callable[[float, int], bool],
        step: Callable[[float, int], None],
        *,
        gated: bool = False,
    ) -> None:
        self.io = io
        self.ready = ready
        self.step = step
        self.gated = gated
        self.next_step = 0
        self.granted = -1
        self.final: int | None = None
        self.dt: float | None = None
        self._report: int | None = None  # the last step of the latest tick: StepDone for it
        self._cpu_start: tuple | None = None  # (step, thread CPU, process CPU, wall) after step 0
        io.subscribe(keys.tick(io.run), Tick, self._on_tick)
        self._done = io.publisher(keys.done(io.run, io.service), StepDone)

    def t(self, k: int) -> float:
        """Time of step k, s: the clock's own formula (k * dt), so stamps agree exactly."""
        return k * self.dt

    def admit(self, key: str, msg: Message) -> bool:
        """Whether an input may count for a step: its stamp must be a step time (k * dt), not
        past the final step, and for a gated component (the dynamics) no later than one step
        past the window granted to it (its inputs answer states it published, the last of
        them state_{k+1} as it finished step k). The others follow the dynamics, whose ticks
        may reach it before theirs reach them: their inputs are bounded by the final step
        only. One that is not is rejected and counted; one for a step done already (a repeat)
        is dropped."""
        if self.dt is None:
            return True  # before the first tick: nothing to judge it by
        k = round(msg.stamp / self.dt)
        if self.t(k) != msg.stamp:
            reason = f"stamp {msg.stamp!r} is no step time (k * {self.dt!r} s)"
        elif self.final is not None and k > self.final:
            reason = f"stamp {msg.stamp!r} is of step {k}, past the run's final step {self.final}"
        elif self.gated and k > self.granted + 1:
            reason = f"stamp {msg.stamp!r} is of step {k}, beyond the steps granted (through {self.granted})"
        else:
            return k >= self.next_step
        self.io.counters.error(f"{key}: {reason}")
        self.io.reject_log(f"rejected input on {key}: {reason}")
        return False

    def _on_tick(self, key: str, tick: Tick) -> None:
        self.dt = tick.dt
        if tick.final:
            self.final = tick.last if self.final is None else min(self.final, tick.last)
        self.granted = (
            max(self.granted, tick.last) if self.final is None else min(max(self.granted, tick.last), self.final)
        )
        self._report = tick.last
        if self.next_step > tick.last:  # done already (worked ahead, or a re-sent tick)
            self._publish_done(tick.last)
        self.poll()

    def _publish_done(self, step: int) -> None:
        self._done.put(StepDone(stamp=self.t(step), seq=self._done.next_seq(), service=self.io.service, step=step))

    def poll(self) -> None:
        """Run every step whose inputs are in (call after any input arrives)."""
        while self.dt is not None:
            k = self.next_step
            if (self.gated and k > self.granted) or (self.final is not None and k > self.final):
                return
            t = self.t(k)
            if not self.ready(t, k):
                return
            self.io.sim_time = t
            self.step(t, k)
            self.next_step = k + 1
            if self._cpu_start is None:  # from the first step on: start-up (compiling) excluded
                self._cpu_start = (k, time.thread_time(), time.process_time(), time.monotonic())
            if k == self._report:
                self._publish_done(k)

    def cpu_report(self) -> str | None:
        """CPU time per step since the first step (this thread, the whole process) and wall
        time per step, as a log line; None before two steps."""
        if self._cpu_start is None or self.next_step - 1 <= self._cpu_start[0]:
            return None
        k0, thread0, process0, wall0 = self._cpu_start
        n = self.next_step - 1 - k0
        return (
            f"{n} steps: CPU {1e6 * (time.thread_time() - thread0) / n:.0f} us per step in the main thread, "
            f"{1e6 * (time.process_time() - process0) / n:.0f} us in the process; "
            f"wall {1e6 * (time.monotonic() - wall0) / n:.0f} us per step"
        )


class Rate:
    """Realtime pacing with catch-up: deadlines at ``start + n * period``; a caller that is
    late by several periods runs once and skips to the next deadline still ahead.

    Parameters
    ----------
    period : float
        Period, s.
    start : float
        Time of the first deadline, s (monotonic clock).
    """

    def __init__(self, period: float, start: float) -> None:
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period must be finite and > 0, got {period!r}")
        self.period = period
        self.next = start

    def due(self, now: float) -> bool:
        """True (and the next deadline set) if a deadline has passed at ``now``."""
        if now < self.next:
            return False
        self.next += self.period * (math.floor((now - self.next) / self.period) + 1)
        return True


class Stamped:
    """The latest few messages of each vessel, by stamp: what a lockstep step waits for
    (``state_k`` of every vessel, say) may arrive before the step's tick or before the
    inputs of other vessels. Not thread-safe: a component's handlers all run on one thread.

    Parameters
    ----------
    keep : int
        Stamps kept per vessel (older ones are dropped).
    """

    def __init__(self, keep: int = 64) -> None:
        self.keep = keep
        self._by_vessel: dict[str, dict[float, Message]] = {}

    def put(self, vessel_id: str, stamp: float, message: Message) -> None:
        slot = self._by_vessel.setdefault(vessel_id, {})
        slot[stamp] = message
        if len(slot) > self.keep:
            del slot[min(slot)]

    def latest(self, vessel_id: str) -> Message | None:
        """The newest message of a vessel, or None."""
        slot = self._by_vessel.get(vessel_id)
        return slot[max(slot)] if slot else None

    def has(self, vessel_ids, stamp: float) -> bool:
        """Whether a message stamped ``stamp`` is in for every vessel of ``vessel_ids``."""
        by_vessel = self._by_vessel
        for v in vessel_ids:  # (a loop, not all() of a generator: asked several times a step)
            slot = by_vessel.get(v)
            if slot is None or stamp not in slot:
                return False
        return True

    def get(self, vessel_ids, stamp: float) -> dict[str, Message]:
        """The messages stamped ``stamp`` of every vessel (:meth:`has` must be True)."""
        return {v: self._by_vessel[v][stamp] for v in vessel_ids}
