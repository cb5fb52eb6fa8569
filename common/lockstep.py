"""The lockstep clock protocol (docs/concepts/lockstep.md): the barrier, and the blocking participant for outside code.

May touch: the bus (for :class:`Participant`); :class:`StepBarrier` is pure.

The clock publishes ``Tick{step k, t_k, dt}`` on ``clock/tick``; every participant computes
its part of step k and publishes ``StepDone{service, step k}`` on ``clock/done/<service>``;
the clock sends k+1 only when every participant named on its command line is done with k.
A participant that misses a step within the step timeout, or whose liveliness token
vanishes, ends the run with an error naming it.

Windows: a tick may grant steps k .. ``through`` at once. Each participant then goes from
step to step as its stamped inputs come (the causal order within a step is the same as with
one tick per step, so every output is byte for byte the same) and reports StepDone once, for
``through``. That saves a tick and a StepDone per participant per step: the clock still
bounds how far anyone runs ahead, and a hung participant is still named at the first step
timeout (one that answers its health is slow, not hung: the window then gets the timeout
per step). A single-step tick carries no ``through`` on the wire.

Duplicates are harmless by construction: the clock re-sends tick k while it waits (so a
tick sent before a subscriber was matched is not lost), and a participant that sees a tick
it already finished only re-publishes its StepDone.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable

from . import keys
from .bus import Bus
from .messages import StepDone, Tick


#: Most steps one tick may grant. A participant off the chain (the world) may lag a window
#: behind the dynamics, so a component's :class:`~.component.Stamped` keeps more stamps than this.
MAX_WINDOW = 50
#: Steps per tick of ``shipsim run``: one tick and one StepDone per participant per simulated
#: second at 10 Hz (benchmarks/bench_stack.py measures a window of 1 beside it).
DEFAULT_WINDOW = 10


class StepBarrier:
    """Who has finished the current step (pure bookkeeping, no I/O).

    Parameters
    ----------
    participants : iterable of str
        Names of every participant the clock waits for.
    """

    def __init__(self, participants: Iterable[str]) -> None:
        self.participants = tuple(dict.fromkeys(participants))
        if not self.participants:
            raise ValueError("a lockstep run needs at least one participant")
        self.step = -1
        self._done: set[str] = set()

    def begin(self, step: int) -> None:
        """Start waiting for ``step``."""
        self.step = step
        self._done = set()

    def mark_done(self, service: str, step: int) -> bool:
        """Record a StepDone; True if it completed a participant's current step."""
        if step != self.step or service not in self.participants or service in self._done:
            return False
        self._done.add(service)
        return True

    def missing(self) -> list[str]:
        """Participants not yet done with the current step, in their given order."""
        return [p for p in self.participants if p not in self._done]

    @property
    def complete(self) -> bool:
        return len(self._done) == len(self.participants)


class Participant:
    """Runs a service's step function once per step of each tick and reports done once
    per tick (for the window's last step).

    Parameters
    ----------
    bus : Bus
        The service's bus; its service name is the participant name.
    on_tick : callable
        ``on_tick(tick)`` computes step ``tick.step`` (it may publish on the bus).
    prepare : callable, optional
        ``prepare(t)`` computes and publishes the step at time ``t`` if its inputs are
        already in (waiting a moment at most) and returns True, else False. With it, step
        k+1 is worked ahead once done k is reported (see :meth:`_work_ahead`).
    ahead_timeout : float
        How long to try working ahead before waiting for the tick instead, s.
    """

    def __init__(
        self,
        bus: Bus,
        on_tick: Callable[[Tick], None],
        prepare: Callable[[float], bool] | None = None,
        ahead_timeout: float = 1.0,
    ) -> None:
        self.bus = bus
        self.on_tick = on_tick
        self.prepare = prepare
        self.ahead_timeout = ahead_timeout
        self.last_step = -1
        self._ahead_t: float | None = None
        self._ticks = bus.subscribe_queue(keys.tick(bus.run), Tick)
        self._done = bus.publisher(keys.done(bus.run, bus.service), StepDone)

    def _report(self, tick: Tick) -> None:
        self._done.put(
            StepDone(
                stamp=tick.last * tick.dt if tick.through is not None else tick.t,
                seq=self._done.next_seq(),
                service=self.bus.service,
                step=tick.last,
            )
        )

    def serve_one(self, timeout: float, stop: threading.Event | None = None) -> bool:
        """Handle at most one tick (all steps of its window, unless ``stop`` is set on the
        way); False if none arrived within ``timeout`` seconds."""
        item = self._ticks.get(timeout)
        if item is None:
            return False
        tick = item[1]
        if tick.last <= self.last_step:  # a re-sent tick: say again that it is done
            if tick.last == self.last_step:
                self._report(tick)
            return True
        for step in range(max(tick.step, self.last_step + 1), tick.last + 1):
            if stop is not None and stop.is_set():
                return True  # the run is over: no StepDone for a window not done
            sub = tick if tick.through is None else self._step_of(tick, step)
            self.bus.sim_time = sub.t
            if self._ahead_t != sub.t:  # else this step's output went out before its tick came
                self.on_tick(sub)
            self._ahead_t = None
            if stop is not None and stop.is_set():
                return True  # stopped during the step: on_tick may have left it undone
            self.last_step = step
        self._report(tick)
        self._work_ahead(tick)
        return True

    @staticmethod
    def _step_of(tick: Tick, step: int) -> Tick:
        """Step ``step`` of the window ``tick`` as a single-step tick (t by the clock's own
        formula, step * dt, so stamps equal those of single-step ticks exactly)."""
        return Tick(
            stamp=step * tick.dt,
            seq=tick.seq,
            step=step,
            t=step * tick.dt,
            dt=tick.dt,
            final=tick.final and step == tick.last,
        )

    def _work_ahead(self, tick: Tick) -> None:
        """With done k reported, compute step k+1 as soon as its inputs are in, without
        waiting for tick k+1: the output depends only on the inputs' stamps, so the run stays
        deterministic, and the next service in the chain has it when the tick comes. Gives
        up when a tick arrives or after ``ahead_timeout`` s (the tick path then does it)."""
        self._ahead_t = None
        if self.prepare is None or tick.final:  # no step k+1 will come
            return
        t_next = (tick.last + 1) * tick.dt  # the clock's own formula: equal to tick k+1's t
        deadline = time.monotonic() + self.ahead_timeout
        while self._ticks.qsize() == 0 and time.monotonic() < deadline:
            if self.prepare(t_next):
                self._ahead_t = t_next
                return

    def serve(self, stop: threading.Event, poll: float = 0.2) -> None:
        """Serve ticks until ``stop`` is set; then log the CPU time it took per step (this
        thread's, and the whole process's with its Zenoh threads) from the first step on."""
        start = None
        while not stop.is_set():
            self.serve_one(poll, stop)
            if start is None and self.last_step >= 0:  # start-up (imports, compiling) excluded
                start = (self.last_step, time.thread_time(), time.process_time(), time.monotonic())
        if start is not None and self.last_step > start[0]:
            n = self.last_step - start[0]
            self.bus.log.info(
                "%d steps: CPU %.0f us per step in the main thread, %.0f us in the process; wall %.0f us per step",
                n,
                1e6 * (time.thread_time() - start[1]) / n,
                1e6 * (time.process_time() - start[2]) / n,
                1e6 * (time.monotonic() - start[3]) / n,
            )
