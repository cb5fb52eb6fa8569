"""Lockstep clock protocol: the barrier, and three participants in three processes."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import queue
import signal
import sys
import threading
from pathlib import Path

import msgpack
import pytest

from conftest import wait_until
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.lockstep import Participant, StepBarrier
from shipsim.common.messages import Health, StepDone, Tick
from shipsim.common.zenoh_config import BusConfig


def test_barrier_completes_only_when_all_are_done():
    b = StepBarrier(["dyn", "lidar", "auto"])
    b.begin(0)
    assert b.mark_done("dyn", 0) and not b.complete
    assert not b.mark_done("dyn", 0)  # duplicates do not count twice
    assert not b.mark_done("lidar", 1)  # a done for another step is ignored
    assert not b.mark_done("stranger", 0)
    assert b.missing() == ["lidar", "auto"]
    b.mark_done("auto", 0)
    b.mark_done("lidar", 0)
    assert b.complete and b.missing() == []
    b.begin(1)
    assert not b.complete and b.missing() == ["dyn", "lidar", "auto"]


def test_barrier_needs_participants():
    with pytest.raises(ValueError):
        StepBarrier([])


class _FakeBus:
    """What a Participant uses of a Bus: a tick queue and a done publisher, in memory."""

    def __init__(self):
        self.run, self.service, self.sim_time = "fake", "p", 0.0
        self.ticks, self.done = queue.Queue(), []
        self.log = logging.getLogger("fake")

    def subscribe_queue(self, key, message_type):
        bus = self

        class Q:
            def get(self, timeout=None):
                try:
                    return ("tick", bus.ticks.get(timeout=timeout))
                except queue.Empty:
                    return None

            def qsize(self):
                return bus.ticks.qsize()

        return Q()

    def publisher(self, key, message_type):
        bus = self

        class P:
            def next_seq(self):
                return len(bus.done)

            def put(self, msg):
                bus.done.append(msg)

        return P()


def _tick(step, through=None, final=False, dt=0.1):
    return Tick(stamp=step * dt, step=step, t=step * dt, dt=dt, through=through, final=final)


def test_a_window_tick_runs_every_step_in_order_and_reports_once():
    bus, seen = _FakeBus(), []
    part = Participant(bus, lambda tick: seen.append(tick))
    bus.ticks.put(_tick(0, through=4))
    assert part.serve_one(1.0)
    assert [(t.step, t.t, t.final) for t in seen] == [(k, k * 0.1, False) for k in range(5)]
    assert [(d.step, d.stamp) for d in bus.done] == [(4, 4 * 0.1)]  # one StepDone, for the window's last step
    bus.ticks.put(_tick(0, through=4))  # the clock re-sends the window while it waits
    part.serve_one(1.0)
    assert len(seen) == 5 and [d.step for d in bus.done] == [4, 4]  # done again, nothing computed twice
    bus.ticks.put(_tick(5, through=7, final=True))
    part.serve_one(1.0)
    assert [t.step for t in seen[5:]] == [5, 6, 7] and [t.final for t in seen[5:]] == [False, False, True]
    assert bus.done[-1].step == 7


def test_single_step_ticks_still_work_and_windows_are_validated():
    bus, seen = _FakeBus(), []
    part = Participant(bus, lambda tick: seen.append(tick.step))
    for k in range(3):
        bus.ticks.put(_tick(k))
        part.serve_one(1.0)
    assert seen == [0, 1, 2] and [d.step for d in bus.done] == [0, 1, 2]
    with pytest.raises(ValueError, match="precedes"):
        _tick(5, through=4)


def test_a_window_stopped_on_the_way_reports_nothing():
    stop, bus, seen = threading.Event(), _FakeBus(), []

    def on_tick(tick):
        seen.append(tick.step)
        if tick.step == 2:
            stop.set()  # SIGINT in the middle of a window

    part = Participant(bus, on_tick)
    bus.ticks.put(_tick(0, through=9))
    part.serve_one(1.0, stop)
    assert seen == [0, 1, 2] and bus.done == []  # a window not done is never reported done


def test_a_stop_during_the_last_step_of_a_window_reports_nothing():
    stop, bus, seen = threading.Event(), _FakeBus(), []

    def on_tick(tick):
        seen.append(tick.step)
        if tick.step == 4:
            stop.set()  # SIGTERM while the last step waits for its inputs: it returns undone

    part = Participant(bus, on_tick)
    bus.ticks.put(_tick(0, through=4))
    part.serve_one(1.0, stop)
    assert seen == [0, 1, 2, 3, 4] and bus.done == [] and part.last_step == 3


def test_a_single_step_tick_is_encoded_as_before_windows():
    """Without a window the payload has no ``through`` key: a participant that predates
    windows (and rejects unknown fields) still decodes every tick of ``--window 1``."""
    single = msgpack.unpackb(codec.encode(_tick(3)))
    assert set(single) == {"schema", "stamp", "seq", "step", "t", "dt", "final"}
    assert msgpack.unpackb(codec.encode(_tick(3, through=9)))["through"] == 9
    assert codec.decode(codec.encode(_tick(3)), Tick).through is None


def test_work_ahead_follows_the_window_end():
    bus, asked = _FakeBus(), []
    part = Participant(bus, lambda tick: None, prepare=lambda t: asked.append(round(t, 9)) or True)
    bus.ticks.put(_tick(0, through=3))
    part.serve_one(1.0)
    assert asked == [0.4]  # step 4, the first of the next window, is worked ahead


def _echo(run, name, router, *extra):
    return [
        sys.executable,
        "-m",
        "shipsim.services.clock.echo",
        "--run",
        run,
        "--name",
        name,
        "--connect",
        router,
        *extra,
    ]


def _clock(run, router, names, *extra):
    argv = [sys.executable, "-m", "shipsim.services.clock", "--run", run, "--connect", router, *extra]
    for n in names:
        argv += ["--participant", n]
    return argv


def _journal(path: Path) -> dict[int, tuple[float, float]]:
    rows = [line.split() for line in path.read_text().splitlines()]
    return {int(s): (float(r), float(d)) for s, r, d in rows}


@pytest.mark.integration
@pytest.mark.parametrize("window", [1, 7])
def test_ticks_advance_only_when_every_participant_is_done(router, procs, tmp_path, window):
    names = ["fast", "slow", "medium"]
    work = {"fast": 0, "slow": 15, "medium": 5}
    steps = 40
    run = f"ls1w{window}"
    for n in names:
        procs(_echo(run, n, router, "--work-ms", str(work[n]), "--journal", str(tmp_path / f"{n}.txt")))
    summary = tmp_path / "summary.json"
    clock = procs(
        _clock(run, router, names, "--steps", str(steps), "--window", str(window), "--summary", str(summary)), text=True
    )
    clock.wait(timeout=60)
    assert clock.returncode == 0, clock.stderr.read()
    s = json.loads(summary.read_text())
    assert s["outcome"] == "completed" and s["steps"] == steps and s["sim_time_s"] == pytest.approx(steps * 0.1)
    journals = {n: _journal(tmp_path / f"{n}.txt") for n in names}
    for n in names:
        assert sorted(journals[n]) == list(range(steps)), f"{n} computed every step exactly once"
    for k in range(window - 1, steps - 1, window):  # the last step of each window (40 = 5 x 7 + 5)
        latest_done_k = max(journals[n][k][1] for n in names)
        earliest_recv_next = min(journals[n][k + 1][0] for n in names)
        assert earliest_recv_next > latest_done_k, f"tick {k + 1} went out before every participant finished {k}"
    assert s["wall_time_s"] >= steps * 0.015  # the slow participant paces the run


@contextlib.contextmanager
def _single_step_participant(router: str, run: str, name: str, tick_model):
    """An outside participant that decodes ticks with ``tick_model`` and answers each one
    for its first step only, as one written before windows would."""
    with Bus(name, run, BusConfig(connect=[router])) as bus:
        done = bus.publisher(keys.done(run, name), StepDone)
        bus.subscribe(keys.tick(run), tick_model, lambda k, t: done.put(StepDone(stamp=t.t, service=name, step=t.step)))
        bus.announce()
        yield


@pytest.mark.integration
def test_a_participant_that_does_not_know_windows_is_named(router, procs, tmp_path):
    """An outside participant written for single-step ticks answers a window's first step
    only: the run ends at once with a hint, instead of a timeout."""
    with _single_step_participant(router, "ls5", "legacy", Tick):
        clock = procs(_clock("ls5", router, ["legacy"], "--window", "10", "--step-timeout", "30"), text=True)
        _, err = clock.communicate(timeout=30)
    assert clock.returncode == 3 and "legacy" in err and "--window 1" in err


@pytest.mark.integration
def test_a_window_slower_than_the_step_timeout_goes_on_while_everyone_answers(router, procs, tmp_path):
    """40 ms per step, windows of 10 steps, a 0.3 s step timeout: each window takes longer
    than the timeout, but every participant still answers its health, so the window gets the
    timeout per step and the run completes."""
    for n in ("a", "b"):
        procs(_echo("ls6", n, router, "--work-ms", "40"))
    clock = procs(
        _clock("ls6", router, ["a", "b"], "--steps", "30", "--window", "10", "--step-timeout", "0.3"), text=True
    )
    _, err = clock.communicate(timeout=60)
    assert clock.returncode == 0, err


@pytest.mark.integration
def test_a_participant_that_rejects_windowed_ticks_is_named_with_the_way_out(router, procs):
    """A participant built before windows decodes ticks with a model that forbids unknown
    fields: it rejects every windowed tick (its health says so), and the clock says which
    one and to use --window 1, at the first step timeout."""
    from typing import ClassVar

    from shipsim.common.messages import Message

    class OldTick(Message):  # Tick/1 as it was: no ``through``
        SCHEMA: ClassVar[str] = "shipsim.Tick/1"
        step: int
        t: float
        dt: float
        final: bool = False

    with _single_step_participant(router, "ls7", "old", OldTick):
        clock = procs(_clock("ls7", router, ["old"], "--window", "10", "--step-timeout", "1"), text=True)
        _, err = clock.communicate(timeout=30)
    assert clock.returncode == 3 and "old rejects the ticks" in err and "--window 1" in err


@pytest.mark.integration
def test_a_participant_that_stops_answering_ends_the_run_naming_it(router, procs, tmp_path):
    names = ["dynamics", "lidar", "autonomy"]
    echoes = {n: procs(_echo("ls2", n, router)) for n in names}
    summary = tmp_path / "summary.json"
    clock = procs(_clock("ls2", router, names, "--step-timeout", "1.5", "--summary", str(summary)), text=True)
    with Bus("probe", "ls2", BusConfig(mode="peer", connect=[router])) as probe:

        def step():
            replies = probe.query(keys.health("ls2", "clock"), Health, timeout=1.0)
            return replies[0].details.get("step", 0) if replies else 0

        assert wait_until(lambda: step() > 20, 30.0), "the clock is ticking"
        os.killpg(echoes["lidar"].pid, signal.SIGSTOP)  # frozen: alive but silent
        clock.wait(timeout=15)
    _, err = clock.communicate(timeout=5)
    assert clock.returncode == 3
    assert "no StepDone from lidar" in err
    s = json.loads(summary.read_text())
    assert s["outcome"] == "error" and "lidar" in s["error"] and "dynamics" not in s["error"]


@pytest.mark.integration
def test_a_participant_that_dies_ends_the_run_at_once(router, procs, tmp_path):
    names = ["a", "b"]
    echoes = {n: procs(_echo("ls3", n, router)) for n in names}
    clock = procs(_clock("ls3", router, names, "--step-timeout", "30"), text=True)
    with Bus("probe", "ls3", BusConfig(mode="peer", connect=[router])) as probe:
        assert wait_until(lambda: bool(probe.query(keys.health("ls3", "clock"), Health, timeout=1.0)), 20.0)
        wait_until(lambda: False, 0.5)
        echoes["b"].terminate()
        clock.wait(timeout=15)  # far sooner than the 30 s step timeout
    _, err = clock.communicate(timeout=5)
    assert clock.returncode == 3 and "participant b died" in err


@pytest.mark.integration
def test_a_participant_that_never_comes_up_is_named(router, procs):
    procs(_echo("ls4", "here", router))
    clock = procs(_clock("ls4", router, ["here", "missing"], "--start-timeout", "2"), text=True)
    _, err = clock.communicate(timeout=20)
    assert clock.returncode == 3 and "participant missing did not come up" in err
