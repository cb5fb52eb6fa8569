"""The lockstep clock component: tick k (steps k .. k+W-1) once every participant is done with the last.

May touch: its :class:`~shipsim.common.host.ComponentIO` (``clock/tick`` out;
``clock/done/*``, ``world/verdict`` and the participants' liveliness in; their health
queried when they are late), the step barrier. No transport.

It waits until every participant is alive, then grants windows of ``window`` steps. When
the world's verdict ends the run at step k, the clock sends a final tick for step k, waits
until every participant is done with it, and finishes: no one computes past the end.
A window not done within ``step_timeout`` ends the run if a missing participant does not
answer its health (frozen or hung) or rejects the ticks; if all answer, the window gets
``step_timeout`` per step. A participant that dies (liveliness lost) ends the run at once;
one that answered its health while starting and then falls silent (frozen or hung during
start-up) is named within ``step_timeout`` of its last answer; one that only starts slowly
(it keeps answering ``starting``, or has not opened its session yet) gets ``start_timeout``.
"""

from __future__ import annotations

import json
from pathlib import Path

from shipsim.common import keys
from shipsim.common.component import Component
from shipsim.common.lockstep import MAX_WINDOW, StepBarrier
from shipsim.common.messages import Health, StepDone, Tick, Verdict


class LockstepFailure(RuntimeError):
    """The run cannot go on: the message names the participant at fault."""


def _done_matches_key(key: str, msg: StepDone) -> str | None:
    if keys.service_of_done_key(key) != msg.service:
        return f"StepDone of {msg.service!r} published on another service's key"
    return None


class Clock(Component):
    """Parameters
    ----------
    participants : list of str
        Services that must report every step.
    dt : float
        Control period, s.
    steps : int, optional
        Run at most this many steps (0 .. steps-1); None: until the world's verdict ends it.
    window : int
        Steps granted per tick (the outputs do not depend on it).
    step_timeout, start_timeout, resend : float
        Longest wait for a tick's StepDones; for every participant to come up; re-send the
        current tick after this long without progress, s.
    """

    name = "clock"

    def __init__(
        self,
        participants: list[str],
        dt: float,
        *,
        steps: int | None = None,
        window: int = 1,
        step_timeout: float = 5.0,
        start_timeout: float = 30.0,
        resend: float = 0.5,
        summary_path=None,
    ) -> None:
        if not 1 <= window <= MAX_WINDOW:
            raise ValueError(f"window must be 1 .. {MAX_WINDOW} steps, got {window}")
        self.barrier = StepBarrier(participants)
        self.dt = dt
        self.steps = steps
        self.window = window
        self.step_timeout = step_timeout
        self.start_timeout = start_timeout
        self.resend = resend
        self.summary_path = summary_path
        self.step = 0  # the first step of the window being waited for
        self.end: Verdict | None = None
        self.outcome = "stopped"
        self.error = ""
        self.started: float | None = None  # wall time of the first tick
        self.finished: float | None = None
        self._alive: set[str] = set()
        self._tick_msg: Tick | None = None

    def start(self, io) -> None:
        self.io = io
        io.watch_liveliness(keys.alive_any(io.run), self._on_alive)
        io.subscribe(keys.done_any(io.run), StepDone, self._on_done, check=_done_matches_key)
        io.subscribe(keys.verdict(io.run), Verdict, self._on_verdict)
        self._tick = io.publisher(keys.tick(io.run), Tick)
        io.set_details(
            lambda: {"step": self.step, "t": self.step * self.dt, "waiting_for": ",".join(self.barrier.missing())[:200]}
        )
        self._since = self._created = io.now()
        self._probed = -float("inf")
        self._answered: dict[str, float] = {}  # participant -> last time it answered health while starting
        self._deadline_extended = False
        io.every(min(0.05, self.resend), self._watch)

    # -- events --------------------------------------------------------------------------
    def _on_alive(self, key: str, alive: bool) -> None:
        name = keys.service_of_alive_key(key)
        if name not in self.barrier.participants:
            return
        if alive:
            self._alive.add(name)
            if self._tick_msg is None and len(self._alive) == len(self.barrier.participants):
                self.io.log.info("all %d participants alive; ticking", len(self._alive))
                self.started = self.io.now()
                self._send_window()
        elif name in self._alive:
            self._fail(f"participant {name} died (liveliness lost) at step {self.step}")

    def _on_done(self, key: str, done: StepDone) -> None:
        tick = self._tick_msg
        if tick is None or self.outcome != "stopped":
            return
        if tick.last > tick.step and done.step == tick.step and done.service in self.barrier.participants:
            self._fail(
                f"participant {done.service} answered tick {tick.step} for step {tick.step} alone, not for "
                f"the window {tick.step}-{tick.last}: it does not know windowed ticks (Tick.through); run "
                "with --window 1"
            )
            return
        if self.barrier.mark_done(done.service, done.step) and self.barrier.complete:
            self._advance()

    def _on_verdict(self, key: str, verdict: Verdict) -> None:
        if self.end is not None or verdict.outcome == "running" or verdict.step is None:
            return
        self.end = verdict
        self.io.log.info("the world ends the run at step %d: %s (%s)", verdict.step, verdict.outcome, verdict.reason)
        tick = self._tick_msg
        if tick is not None and tick.step <= verdict.step <= tick.last and not tick.final:
            self._send(verdict.step, verdict.step, final=True)  # the end lies in the window granted

    # -- ticking -------------------------------------------------------------------------
    def _advance(self) -> None:
        tick = self._tick_msg
        if tick.final:
            self.outcome = "completed"
            self.finished = self.io.now()
            self.io.finish(0, "completed")
            return
        self.step = tick.last + 1
        self._send_window()

    def _send_window(self) -> None:
        k = self.step
        if self.steps is not None and k >= self.steps:  # no step at all (--steps 0)
            self.outcome, self.finished = "completed", self.io.now()
            self.io.finish(0, "completed")
            return
        if self.end is not None:
            self._send(self.end.step, self.end.step, final=True)
            return
        last = k + self.window - 1
        final = False
        if self.steps is not None and last >= self.steps - 1:
            last, final = self.steps - 1, True
        self._send(k, last, final=final)

    def _send(self, k: int, last: int, *, final: bool) -> None:
        t = k * self.dt
        self.step = k
        self._tick_msg = Tick(
            stamp=t, seq=self._tick.next_seq(), step=k, t=t, dt=self.dt, final=final, through=last if last > k else None
        )
        self.barrier.begin(last)
        self.io.sim_time = t
        self._since = self._sent = self.io.now()
        self._deadline_extended = False
        self._tick.put(self._tick_msg)

    # -- timeouts ------------------------------------------------------------------------
    def _watch(self) -> None:
        if self.outcome != "stopped":
            return
        now = self.io.now()
        try:
            if self._tick_msg is None:
                self._watch_start(now)
            else:
                self._watch_step(now)
        except LockstepFailure as exc:
            self._fail(str(exc))

    def _watch_start(self, now: float) -> None:
        missing = [p for p in self.barrier.participants if p not in self._alive]
        if now - self._created > self.start_timeout:
            raise LockstepFailure(f"participant {', '.join(missing)} did not come up within {self.start_timeout:g} s")
        if now - self._probed < 1.0:
            return
        self._probed = now  # who of the missing answers its health ("starting")?
        for h in self.io.query(keys.health_any(self.io.run), Health, timeout=1.0):
            if h.service in missing:
                self._answered[h.service] = self.io.now()
        now = self.io.now()
        frozen = [p for p in missing if p in self._answered and now - self._answered[p] > self.step_timeout]
        if frozen:  # it answered while starting, then fell silent: it will not come up
            raise LockstepFailure(
                f"participant {', '.join(frozen)} stopped answering health queries while starting "
                f"(frozen or hung): silent for {self.step_timeout:g} s"
            )

    def _watch_step(self, now: float) -> None:
        tick = self._tick_msg
        n = tick.last - tick.step + 1
        deadline = self.step_timeout * (n if self._deadline_extended else 1)
        if now - self._since > deadline:
            health = self._health(self.barrier.missing())
            for name, h in health.items():
                if h is not None and "clock/tick" in h.last_error:
                    raise LockstepFailure(
                        f"participant {name} rejects the ticks ({h.last_error[:200]}): a participant that predates "
                        "windowed ticks cannot decode them; run with --window 1"
                    )
            if not self._deadline_extended and n > 1 and all(h is not None for h in health.values()):
                self._deadline_extended = True  # all answer: slow, not stuck
                return
            raise self._timeout(tick, deadline, health)
        if now - self._sent >= self.resend:  # a tick sent before a subscriber was matched is not lost
            self._tick.put(self._tick_msg)
            self._sent = now

    def _health(self, names: list[str]) -> dict[str, Health | None]:
        """The health of each of ``names`` (None: no answer: frozen or hung; a participant
        that only waits for another's output still answers)."""
        if not names:
            return {}
        answered = {h.service: h for h in self.io.query(keys.health_any(self.io.run), Health, timeout=1.0)}
        return {name: answered.get(name) for name in names}  # one query of 1 s, whoever is missing

    def _timeout(self, tick: Tick, waited: float, health: dict[str, Health | None]) -> LockstepFailure:
        k, last, missing = tick.step, tick.last, list(health)
        text = (
            f"lockstep timeout at step {k if last == k else f'{k}-{last}'} (t = {tick.t:.3f} s): no StepDone "
            f"from {', '.join(missing)} within {waited:g} s"
        )
        silent = [name for name, h in health.items() if h is None]
        if silent and not (len(silent) == len(missing) == 1):
            text += f"; not answering health queries (frozen or hung): {', '.join(silent)}"
        if last > k and not silent:
            text += "; a participant that predates windowed ticks may reject them: try --window 1"
        return LockstepFailure(text)

    def _fail(self, text: str) -> None:
        if self.outcome != "stopped":
            return
        self.io.log.error("%s", text)
        self.io.set_state("error")
        self.outcome, self.error = "error", text
        self.finished = self.io.now()
        self.io.finish(3, text)

    def close(self) -> None:
        """Log the run's account and write it to ``summary_path`` (when given)."""
        if not hasattr(self, "io"):
            return
        s = self.summary()
        self.io.log.info(
            "%s after %d steps, %.3f s simulated in %.3f s", s["outcome"], s["steps"], s["sim_time_s"], s["wall_time_s"]
        )
        if self.summary_path:
            Path(self.summary_path).write_text(json.dumps(s, indent=2) + "\n")

    def summary(self) -> dict:
        """What the clock knows of the run: outcome, steps, times."""
        steps = (self._tick_msg.last + 1) if self.outcome == "completed" and self._tick_msg else self.step
        sim = steps * self.dt
        wall = (self.finished or self.io.now()) - self.started if self.started is not None else 0.0
        return {
            "participants": list(self.barrier.participants),
            "dt": self.dt,
            "window": self.window,
            "outcome": self.outcome,
            "error": self.error,
            "steps": steps,
            "sim_time_s": sim,
            "wall_time_s": wall,
            "real_time_factor": sim / wall if wall > 0 else None,
            "ended_by": self.end.outcome if self.end is not None else None,
            "end_step": self.end.step if self.end is not None else None,
        }
