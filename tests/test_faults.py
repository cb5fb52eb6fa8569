"""Faults: a frozen lockstep participant, in turn, for each participant."""

from __future__ import annotations

import datetime
import os
import signal
import time

import pytest

from conftest import lockstep_stack, orphans

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("victim", ["world", "dynamics", "lidar", "autonomy"])
def test_a_frozen_lockstep_participant_ends_the_run_with_exit_3_naming_it(tmp_path, victim):
    with lockstep_stack(tmp_path, "stall", "--no-rrd") as (p, pid_of):
        os.kill(pid_of(victim), signal.SIGSTOP)
        t_stop, frozen_at = time.monotonic(), time.time()
        _, err = p.communicate(timeout=60)
        took = time.monotonic() - t_stop
    assert p.returncode == 3, err
    line = next(line for line in err.splitlines() if "lockstep timeout" in line)
    named = line.split("frozen or hung): ")[-1] if "frozen or hung" in line else line.split("no StepDone from ")[1]
    assert named.split(" within")[0].strip() == victim, line  # the message names the frozen service
    assert took < 5.0 + 15.0  # the step timeout (5 s) and the stack's stop, never a hang
    # what docs/concepts/lockstep.md says: the clock names it within the step timeout and its one health
    # query (5 s + 1 s), measured from the freeze to the clock's own error line
    clock_log = (tmp_path / "stall" / "logs" / "clock.log").read_text().splitlines()
    stamp = next(line for line in clock_log if " ERROR " in line and "lockstep timeout" in line)[:23]
    named_at = datetime.datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S,%f").timestamp()
    assert named_at - frozen_at < 5.0 + 1.0 + 1.5  # (1.5 s for a loaded machine's scheduling)
    assert not orphans(tmp_path / "stall"), "no orphan, the frozen one included"


@pytest.mark.integration
def test_a_participant_frozen_while_starting_is_named_within_the_step_timeout(tmp_path, router, procs):
    """One that answered its health while starting and then froze is named a few seconds
    after its last answer (step timeout 2 s), not after the start timeout (60 s); one that
    keeps answering "starting" is waited for."""
    import subprocess
    import sys
    from pathlib import Path

    run = "frz"
    helper = str(Path(__file__).parent / "helpers" / "slow_starter.py")
    starter = procs([sys.executable, helper, run, "slowpoke", router], stdout=subprocess.PIPE, text=True)
    assert starter.stdout.readline().strip() == "starting"
    t0 = time.monotonic()
    clock = procs(
        [
            sys.executable,
            "-m",
            "shipsim.services.clock",
            "--run",
            run,
            "--connect",
            router,
            "--participant",
            "slowpoke",
            "--steps",
            "5",
            "--step-timeout",
            "2",
            "--start-timeout",
            "60",
        ],
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)
    assert clock.poll() is None, "a participant that still answers while starting is waited for"
    os.kill(starter.pid, signal.SIGSTOP)  # now it freezes
    try:
        clock.wait(timeout=30)
        named_after = time.monotonic() - t0
    finally:
        os.kill(starter.pid, signal.SIGCONT)
    err = clock.stderr.read()
    assert clock.returncode == 3, err
    assert "slowpoke stopped answering health queries while starting" in err
    assert named_after < 20.0  # a few seconds after it froze, far from the 60 s start timeout
