"""The lockstep clock process: tick k (steps k .. k+W-1) once every participant is done with the last.

With ``--window W`` each tick grants W steps (see :mod:`shipsim.common.lockstep`): same
outputs, one tick and one StepDone per participant per W steps. A tick not done within
``--step-timeout`` ends the run if a missing participant does not answer its health (frozen
or hung) or rejects the ticks; if all answer, a window gets ``--step-timeout`` per step.

May touch: the bus, the lockstep protocol, argparse, a summary file named on the command line.

Exit status: 0 when the requested steps are done (or on SIGINT/SIGTERM), 3 when a
participant never comes up, misses a step within the step timeout, or dies; the error
names it. 2 for bad usage.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from pathlib import Path

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.lockstep import MAX_WINDOW, StepBarrier
from shipsim.common.messages import Health, StepDone, Tick
from shipsim.common.service import EXIT_INFRA, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments


class LockstepFailure(RuntimeError):
    """The run cannot go on: the message names the participant at fault."""


def _done_matches_key(key: str, msg: StepDone) -> str | None:
    if keys.service_of_done_key(key) != msg.service:
        return f"StepDone of {msg.service!r} published on another service's key"
    return None


class Clock:
    """Drives one lockstep run over a bus.

    Parameters
    ----------
    bus : Bus
        The clock's bus (service name ``clock``).
    participants : list of str
        Services that must report every step.
    dt : float
        Control period, s.
    step_timeout : float
        Longest wait for all StepDone of one tick, s; per step of a window when every
        missing participant still answers its health.
    start_timeout : float
        Longest wait for every participant's liveliness token, s.
    resend : float
        Re-send the current tick after this long without progress, s.
    window : int
        Steps granted per tick: participants compute them one after the other on their
        inputs alone and report once (1: a tick per step). The outputs do not depend on it.
    """

    def __init__(self, bus: Bus, participants: list[str], dt: float, *, step_timeout: float = 5.0,
                 start_timeout: float = 30.0, resend: float = 0.5, window: int = 1) -> None:
        if not 1 <= window <= MAX_WINDOW:
            raise ValueError(f"window must be 1 .. {MAX_WINDOW} steps, got {window}")
        self.bus = bus
        self.barrier = StepBarrier(participants)
        self.dt = dt
        self.step_timeout = step_timeout
        self.start_timeout = start_timeout
        self.resend = resend
        self.window = window
        self.step = 0
        self.last_step: int | None = None  # the final tick's step, when the run has an end
        self._lock = threading.Lock()
        self._alive: set[str] = set()
        self._lost: list[str] = []
        bus.watch_liveliness(keys.alive_any(bus.run), self._on_alive)
        self._done = bus.subscribe_queue(keys.done_any(bus.run), StepDone, check=_done_matches_key)
        self._tick = bus.publisher(keys.tick(bus.run), Tick)
        bus.set_details(lambda: {"step": self.step, "t": self.step * self.dt,
                                 "waiting_for": ",".join(self.barrier.missing())[:200]})

    def _on_alive(self, key: str, alive: bool) -> None:
        name = keys.service_of_alive_key(key)
        if name not in self.barrier.participants:
            return
        with self._lock:
            if alive:
                self._alive.add(name)
            elif name in self._alive:
                self._alive.discard(name)
                self._lost.append(name)

    def _check_lost(self) -> None:
        with self._lock:
            lost = list(self._lost)
        if lost:
            raise LockstepFailure(f"participant {', '.join(lost)} died (liveliness lost) at step {self.step}")

    def _health(self, names: list[str]) -> dict[str, Health | None]:
        """The health of each of ``names`` (None: no answer: frozen or hung; a participant
        that only waits for another's output still answers)."""
        out = {}
        for name in names:
            replies = self.bus.query(keys.health(self.bus.run, name), Health, timeout=1.0)
            out[name] = replies[0] if replies else None
        return out

    def _timeout(self, k: int, last: int, t: float, waited: float, health: dict[str, Health | None]) -> LockstepFailure:
        missing = list(health)
        text = (f"lockstep timeout at step {k if last == k else f'{k}-{last}'} (t = {t:.3f} s): no StepDone from "
                f"{', '.join(missing)} within {waited:g} s")
        silent = [name for name, h in health.items() if h is None]
        if silent and not (len(silent) == len(missing) == 1):
            text += f"; not answering health queries (frozen or hung): {', '.join(silent)}"
        if last > k and not silent:
            text += "; a participant that predates windowed ticks may reject them: try --window 1"
        return LockstepFailure(text)

    def wait_for_participants(self, stop: threading.Event) -> bool:
        """Block until every participant is alive; False if stopped first."""
        deadline = time.monotonic() + self.start_timeout
        while True:
            with self._lock:
                missing = [p for p in self.barrier.participants if p not in self._alive]
            if not missing:
                return True
            if stop.is_set():
                return False
            if time.monotonic() > deadline:
                raise LockstepFailure(
                    f"participant {', '.join(missing)} did not come up within {self.start_timeout:g} s")
            time.sleep(0.01)

    def run_step(self, stop: threading.Event) -> bool:
        """Send the tick of steps ``self.step`` .. (window) and wait until all are done with
        them; False if stopped."""
        k = self.step
        t = k * self.dt
        last = k + self.window - 1 if self.last_step is None else min(k + self.window - 1, self.last_step)
        tick = Tick(stamp=t, seq=self._tick.next_seq(), step=k, t=t, dt=self.dt,
                    final=self.last_step is not None and last >= self.last_step,
                    through=last if last > k else None)
        self.barrier.begin(last)
        self.bus.sim_time = t
        self._tick.put(tick)
        start = last_send = time.monotonic()
        # The step timeout per step of the window, but a window whose participants all still
        # answer their health is slow, not stuck: only then does it get the whole budget.
        deadline, budget = self.step_timeout, self.step_timeout * (last - k + 1)
        while not self.barrier.complete:
            if stop.is_set():
                return False
            self._check_lost()
            now = time.monotonic()
            if now - start > deadline:
                health = self._health(self.barrier.missing())
                for name, h in health.items():
                    if h is not None and "clock/tick" in h.last_error:
                        raise LockstepFailure(
                            f"participant {name} rejects the ticks ({h.last_error[:200]}): a participant that "
                            f"predates windowed ticks cannot decode them; run with --window 1")
                if deadline < budget and all(h is not None for h in health.values()):
                    deadline = budget
                    continue
                raise self._timeout(k, last, t, deadline, health)
            if now - last_send >= self.resend:
                self._tick.put(tick)
                last_send = now
            item = self._done.get(timeout=max(0.0, min(self.resend - (now - last_send),
                                                       deadline - (now - start))) + 1e-3)
            if item is not None:
                done = item[1]
                if last > k and done.step == k and done.service in self.barrier.participants:
                    raise LockstepFailure(
                        f"participant {done.service} answered tick {k} for step {k} alone, not for the window "
                        f"{k}-{last}: it does not know windowed ticks (Tick.through); run with --window 1")
                self.barrier.mark_done(done.service, done.step)
        self.step = last + 1
        return True


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.clock",
        description="Lockstep clock: publishes the next tick only when every participant reported StepDone for the "
                    "last step of the current one.",
    )
    p.add_argument("--run", required=True, help="run id (namespace shipsim/<run>/)")
    p.add_argument("--participant", action="append", required=True, metavar="NAME",
                   help="service that must report every step (repeatable)")
    p.add_argument("--dt", type=float, default=0.1, help="control period, s (default %(default)s)")
    p.add_argument("--steps", type=int, default=None, help="stop after this many steps (default: run until stopped)")
    p.add_argument("--step-timeout", type=float, default=5.0,
                   help="end the run (exit 3) if a tick is not done within this, s (per step of a window when the "
                        "missing participants still answer their health) (default %(default)s)")
    p.add_argument("--start-timeout", type=float, default=30.0,
                   help="longest wait for every participant to come up, s (default %(default)s)")
    p.add_argument("--resend", type=float, default=0.5,
                   help="re-send the current tick after this long without progress, s (default %(default)s)")
    p.add_argument("--window", type=int, default=1, metavar="STEPS",
                   help=f"steps granted per tick, 1 .. {MAX_WINDOW}: fewer ticks and StepDones, same outputs "
                        "(default %(default)s)")
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary of the run here")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    problems = []
    if not (math.isfinite(args.dt) and args.dt > 0):
        problems.append("--dt must be a positive number of seconds")
    if not 1 <= args.window <= MAX_WINDOW:
        problems.append(f"--window must be 1 .. {MAX_WINDOW} steps")
    if args.steps is not None and args.steps < 0:
        problems.append("--steps must be >= 0")
    for name, value in (("--step-timeout", args.step_timeout), ("--start-timeout", args.start_timeout),
                        ("--resend", args.resend)):
        if not (math.isfinite(value) and value > 0):
            problems.append(f"{name} must be a positive number of seconds")
    for name in args.participant:
        try:
            keys.check_id(name, "--participant")
        except keys.InvalidIdError as exc:
            problems.append(str(exc))
    if problems:
        for line in problems:
            print(f"clock: {line}", file=sys.stderr)
        return 2
    log = setup_logging("clock", args.log_level)
    stop = stop_event()
    summary = {"participants": args.participant, "dt": args.dt, "window": args.window, "outcome": "stopped", "error": ""}
    status = 0
    bus = open_bus("clock", args.run, args)
    try:
        clock = Clock(bus, args.participant, args.dt, step_timeout=args.step_timeout,
                      start_timeout=args.start_timeout, resend=args.resend, window=args.window)
        bus.announce()
        t0 = time.perf_counter()
        try:
            if clock.wait_for_participants(stop):
                log.info("all %d participants alive; ticking", len(args.participant))
                t0 = time.perf_counter()
                clock.last_step = None if args.steps is None else args.steps - 1
                while args.steps is None or clock.step < args.steps:
                    if not clock.run_step(stop):
                        break
                else:
                    summary["outcome"] = "completed"
        except LockstepFailure as exc:
            log.error("%s", exc)
            bus.set_state("error")
            summary.update(outcome="error", error=str(exc))
            status = EXIT_INFRA
        wall = time.perf_counter() - t0
        sim = clock.step * args.dt
        summary.update(steps=clock.step, sim_time_s=sim, wall_time_s=wall,
                       real_time_factor=sim / wall if wall > 0 else None)
        log.info("%s after %d steps, %.3f s simulated in %.3f s", summary["outcome"], clock.step, sim, wall)
        if args.summary:
            args.summary.write_text(json.dumps(summary, indent=2) + "\n")
    finally:
        bus.close()
    return status
