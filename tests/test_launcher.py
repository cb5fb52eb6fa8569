"""The launcher starts processes, reports the first to fail, and leaves nothing behind."""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import pytest

from conftest import pid_alive, wait_until
from shipsim.deploy.launcher import Launcher, ProcessFailure, ProcessSpec

SLEEPER = [sys.executable, "-c", "import time; time.sleep(60)"]
# A process that starts a grandchild of its own and ignores SIGTERM: only SIGKILL of the
# whole process group stops both.
STUBBORN = [
    sys.executable,
    "-c",
    "import signal, subprocess, sys, time; signal.signal(signal.SIGTERM, signal.SIG_IGN);"
    "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']);"
    "print(c.pid, flush=True); time.sleep(60)",
]


def test_main_exit_status_is_returned_and_services_json_lists_every_pid(tmp_path):
    with Launcher(tmp_path, grace=1.0) as lx:
        lx.start(ProcessSpec("sleeper", SLEEPER))
        lx.start(ProcessSpec("main", [sys.executable, "-c", "print('hello'); raise SystemExit(7)"]))
        table = json.loads((tmp_path / "services.json").read_text())
        assert set(table) == {"sleeper", "main"}
        assert table["sleeper"]["pid"] == lx.procs["sleeper"].pid and table["main"]["host"]
        assert len({row["pid"] for row in table.values()}) == 2
        assert lx.wait("main") == 7
    assert (tmp_path / "logs" / "main.log").read_text().strip() == "hello"


def test_another_process_ending_first_is_a_failure_naming_it(tmp_path):
    with Launcher(tmp_path, grace=1.0) as lx:
        lx.start(ProcessSpec("main", SLEEPER))
        lx.start(ProcessSpec("lidar", [sys.executable, "-c", "raise SystemExit(4)"]))
        with pytest.raises(ProcessFailure, match="lidar exited with status 4"):
            lx.wait("main")


def test_stop_kills_stubborn_processes_and_their_children(tmp_path):
    lx = Launcher(tmp_path, grace=0.5)
    p = lx.start(ProcessSpec("stubborn", STUBBORN))
    log = tmp_path / "logs" / "stubborn.log"
    assert wait_until(lambda: log.read_text().strip() != "", 10.0)
    grandchild = int(log.read_text().split()[0])
    assert pid_alive(grandchild)
    lx.stop()
    assert p.poll() is not None
    assert wait_until(lambda: not pid_alive(grandchild), 5.0), "no orphan left behind"


def test_wait_returns_when_asked_to_stop(tmp_path):
    stop = threading.Event()
    with Launcher(tmp_path, grace=1.0) as lx:
        lx.start(ProcessSpec("main", SLEEPER))
        threading.Timer(0.3, stop.set).start()
        assert lx.wait("main", stop) == 130


def test_duplicate_names_are_refused(tmp_path):
    with Launcher(tmp_path, grace=0.5) as lx:
        lx.start(ProcessSpec("x", SLEEPER))
        with pytest.raises(ValueError):
            lx.start(ProcessSpec("x", SLEEPER))


@pytest.mark.integration
def test_lockstep_check_runs_the_stack_as_processes_and_cleans_up(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "lockstep-check",
            "--participants",
            "3",
            "--steps",
            "200",
            "--out",
            str(tmp_path),
            "--run",
            "lc1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["outcome"] == "completed" and summary["steps"] == 200
    assert summary["real_time_factor"] > 1.0
    table = json.loads((tmp_path / "lc1" / "services.json").read_text())
    assert set(table) == {"router", "echo0", "echo1", "echo2", "clock"}
    assert len({row["pid"] for row in table.values()}) == 5
    assert not [pid for pid in (row["pid"] for row in table.values()) if pid_alive(pid)]
    assert (tmp_path / "lc1" / "logs" / "clock.log").exists()


def test_a_process_given_a_longer_grace_may_finish_before_it_is_killed(tmp_path):
    code = (
        "import signal, sys, time\n"
        "signal.signal(signal.SIGTERM, lambda *a: (time.sleep(1.0), sys.exit(0)))\n"
        "print('ready', flush=True)\n"
        "time.sleep(60)\n"
    )
    with Launcher(tmp_path, grace=0.2) as lx:
        slow = lx.start(ProcessSpec("slow", [sys.executable, "-c", code], grace=5.0))
        quick = lx.start(ProcessSpec("quick", [sys.executable, "-c", code]))
        assert wait_until(
            lambda: (
                (tmp_path / "logs" / "slow.log").read_text().startswith("ready")
                and (tmp_path / "logs" / "quick.log").read_text().startswith("ready")
            ),
            30.0,
        )
        lx.stop()
    assert slow.returncode == 0  # it finished its work (a viewer finishing its .rrd)
    assert quick.returncode == -9  # the launcher's own 0.2 s grace: killed
