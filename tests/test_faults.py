"""Faults: a frozen lockstep participant, in turn, for each participant."""

from __future__ import annotations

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
        t_stop = time.monotonic()
        _, err = p.communicate(timeout=60)
        took = time.monotonic() - t_stop
    assert p.returncode == 3, err
    line = next(line for line in err.splitlines() if "lockstep timeout" in line)
    named = line.split("frozen or hung): ")[-1] if "frozen or hung" in line else line.split("no StepDone from ")[1]
    assert named.split(" within")[0].strip() == victim, line  # the message names the frozen service
    assert took < 5.0 + 15.0  # the step timeout (5 s) and the stack's stop, never a hang
    assert not orphans(tmp_path / "stall"), "no orphan, the frozen one included"
