"""Shared fixtures: free loopback ports, an in-process router, subprocess cleanup."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # tests/strategies.py

from shipsim.common.zenoh_config import BusConfig  # noqa: E402
from shipsim.deploy.launcher import free_port  # noqa: E402

# A suite started in the background of a shell without job control (nohup ... &) inherits
# SIGINT ignored, and so would every process it starts: the tests that stop a run with Ctrl-C
# would then wait for runs that never see it. The processes started here get SIGINT's default.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def port() -> int:
    return free_port()


@pytest.fixture
def router(port):
    """A Zenoh router session in this process on a free loopback port; yields its endpoint."""
    import zenoh

    endpoint = f"tcp/127.0.0.1:{port}"
    session = zenoh.open(BusConfig(mode="router", listen=[endpoint]).build())
    try:
        yield endpoint
    finally:
        session.close()


@pytest.fixture
def peer_config(router):
    """A BusConfig for a peer linked to the test router."""
    return lambda: BusConfig(mode="peer", connect=[router])


@pytest.fixture
def procs():
    """Start subprocesses (own process group); every one is killed at teardown."""
    started: list[subprocess.Popen] = []

    def start(argv, **kw) -> subprocess.Popen:
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        p = subprocess.Popen(
            argv,
            start_new_session=True,
            stdin=subprocess.DEVNULL,
            env={**os.environ, "PYTHONUNBUFFERED": "1", **kw.pop("env", {})},
            **kw,
        )
        started.append(p)
        return p

    yield start
    for p in started:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGCONT)
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        p.wait(timeout=10)
        for stream in (p.stdout, p.stderr):
            if stream:
                stream.close()


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (Linux /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def orphans(run_dir: Path) -> list[str]:
    """The processes of a run's services.json still alive."""
    table = json.loads((run_dir / "services.json").read_text())
    return [name for name, row in table.items() if pid_alive(row["pid"])]


def wait_until(predicate, timeout: float, interval: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


@contextlib.contextmanager
def running_stack(tmp_path: Path, run_id: str, scenario: str, *args: str):
    """``shipsim run SCENARIO ARGS`` with its router on a free loopback port, yielded at once
    as ``(process, router endpoint)`` (stderr piped as text); at exit a run still going is
    stopped with SIGINT, and killed if it has not stopped within 60 s."""
    from shipsim.deploy.launcher import free_port

    port = free_port()
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            scenario,
            *args,
            "--router-port",
            str(port),
            "--run-id",
            run_id,
            "--out",
            str(tmp_path),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        yield p, f"tcp/127.0.0.1:{port}"
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


@contextlib.contextmanager
def lockstep_stack(tmp_path: Path, run_id: str, *args: str, scenario: str = "scenario2"):
    """``shipsim run SCENARIO`` in lockstep, yielded once its clock ticks (and a second
    more) as ``(process, pid_of)``, ``pid_of(name)`` reading services.json; the run is
    killed at exit if it still runs."""
    p = subprocess.Popen(
        [sys.executable, "-m", "shipsim", "run", scenario, *args, "--out", str(tmp_path), "--run-id", run_id],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    clock_log = tmp_path / run_id / "logs" / "clock.log"
    services = tmp_path / run_id / "services.json"
    try:
        assert wait_until(lambda: clock_log.exists() and "ticking" in clock_log.read_text(), 60.0), "no tick"
        time.sleep(1.0)  # well into the run
        yield p, lambda name: json.loads(services.read_text())[name]["pid"]
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
