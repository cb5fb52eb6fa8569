"""Faults: a frozen lockstep participant, in turn, for each participant."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import pid_alive

pytestmark = pytest.mark.integration




@pytest.mark.parametrize("victim", ["world", "dynamics", "lidar", "autonomy"])
def test_a_frozen_lockstep_participant_ends_the_run_with_exit_3_naming_it(tmp_path, victim):
    p = subprocess.Popen([sys.executable, "-m", "shipsim", "run", "scenario2", "--no-rrd", "--out", str(tmp_path),
                          "--run-id", "stall"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    services = tmp_path / "stall" / "services.json"
    try:
        deadline = time.monotonic() + 60
        clock_log = tmp_path / "stall" / "logs" / "clock.log"
        while time.monotonic() < deadline and not (clock_log.exists() and "ticking" in clock_log.read_text()):
            time.sleep(0.1)
        time.sleep(1.0)  # well into the run
        os.kill(json.loads(services.read_text())[victim]["pid"], signal.SIGSTOP)
        t_stop = time.monotonic()
        _, err = p.communicate(timeout=60)
        took = time.monotonic() - t_stop
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 3, err
    line = next(line for line in err.splitlines() if "lockstep timeout" in line)
    named = line.split("frozen or hung): ")[-1] if "frozen or hung" in line else line.split("no StepDone from ")[1]
    assert named.split(" within")[0].strip() == victim, line  # the message names the frozen service
    assert took < 5.0 + 15.0  # the step timeout (5 s) and the stack's stop, never a hang
    table = json.loads(services.read_text())
    assert not [n for n, r in table.items() if pid_alive(r["pid"])], "no orphan, the frozen one included"
