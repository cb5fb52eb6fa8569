"""Lockstep clock protocol: the barrier, and three participants in three processes."""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

import pytest

from conftest import wait_until
from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.lockstep import StepBarrier
from shipsim.common.messages import Health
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


def _echo(run, name, router, *extra):
    return [sys.executable, "-m", "shipsim.services.clock.echo", "--run", run, "--name", name,
            "--connect", router, *extra]


def _clock(run, router, names, *extra):
    argv = [sys.executable, "-m", "shipsim.services.clock", "--run", run, "--connect", router, *extra]
    for n in names:
        argv += ["--participant", n]
    return argv


def _journal(path: Path) -> dict[int, tuple[float, float]]:
    rows = [line.split() for line in path.read_text().splitlines()]
    return {int(s): (float(r), float(d)) for s, r, d in rows}


@pytest.mark.integration
def test_ticks_advance_only_when_every_participant_is_done(router, procs, tmp_path):
    names = ["fast", "slow", "medium"]
    work = {"fast": 0, "slow": 15, "medium": 5}
    steps = 40
    for n in names:
        procs(_echo("ls1", n, router, "--work-ms", str(work[n]), "--journal", str(tmp_path / f"{n}.txt")))
    summary = tmp_path / "summary.json"
    clock = procs(_clock("ls1", router, names, "--steps", str(steps), "--summary", str(summary)), text=True)
    clock.wait(timeout=60)
    assert clock.returncode == 0, clock.stderr.read()
    s = json.loads(summary.read_text())
    assert s["outcome"] == "completed" and s["steps"] == steps and s["sim_time_s"] == pytest.approx(steps * 0.1)
    journals = {n: _journal(tmp_path / f"{n}.txt") for n in names}
    for n in names:
        assert sorted(journals[n]) == list(range(steps)), f"{n} computed every step exactly once"
    for k in range(steps - 1):
        latest_done_k = max(journals[n][k][1] for n in names)
        earliest_recv_next = min(journals[n][k + 1][0] for n in names)
        assert earliest_recv_next > latest_done_k, f"tick {k + 1} went out before every participant finished {k}"
    assert s["wall_time_s"] >= steps * 0.015  # the slow participant paces the run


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
