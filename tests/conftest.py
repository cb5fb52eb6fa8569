"""Shared fixtures: free loopback ports, an in-process router, subprocess cleanup."""

from __future__ import annotations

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
        p = subprocess.Popen(argv, start_new_session=True, stdin=subprocess.DEVNULL,
                             env={**os.environ, "PYTHONUNBUFFERED": "1", **kw.pop("env", {})}, **kw)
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


def wait_until(predicate, timeout: float, interval: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()
