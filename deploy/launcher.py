"""Start a set of processes, watch them, stop them all cleanly.

May touch: subprocess, signals, the run folder (logs/, services.json). Imports no service.

Each process runs in its own session (process group) with stdout and stderr in
``logs/<name>.log`` (appended across restarts); ``services.json`` (name -> pid, host) is
rewritten at every start and restart; a :class:`Keeper` restarts crashed processes by a
:class:`RestartPolicy` (realtime stacks). The
first process to end decides the outcome: the *main* process's exit status, or, if another
process ends first, a failure naming it. :meth:`Launcher.stop` sends SIGTERM to every group,
waits a grace period, then SIGKILLs what is left, so no process outlives the launcher.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from shipsim.common.ports import free_port, wait_for_port  # noqa: F401  (re-exported for deploy)
from shipsim.common.service import PARENT_ENV


@dataclass
class ProcessSpec:
    """One process to start.

    Parameters
    ----------
    name : str
        Name in logs and services.json.
    argv : list of str
        Command line; ``python -m ...`` entries should use :data:`sys.executable`.
    env : dict, optional
        Extra environment variables.
    """

    name: str
    argv: list[str]
    env: dict[str, str] = field(default_factory=dict)
    grace: float | None = None
    """Time it gets between SIGTERM and SIGKILL, s (default: the launcher's)."""


def python_module(module: str, *args: str) -> list[str]:
    """``[sys.executable, "-m", module, *args]``: start a service by its entry point."""
    return [sys.executable, "-m", module, *args]


def launch_router(
    launcher: Launcher,
    run: str,
    listen: str,
    name: str = "router",
    timeout: float = 10.0,
    zenoh_config: str | None = None,
) -> bool:
    """Start a Zenoh router process listening on ``listen`` (with its own json5 file
    ``zenoh_config`` if given); True once it listens.

    Readiness is the router's own ready file, not the port: a port can answer for another
    process (another run's router that took it first), and then this router has exited."""
    ready = launcher.run_dir / f"{name}.ready"
    ready.unlink(missing_ok=True)
    extra = ["--zenoh-config", zenoh_config] if zenoh_config else []
    proc = launcher.start(
        ProcessSpec(
            name,
            python_module(
                "shipsim.deploy.router", "--run", run, "--listen", listen, "--ready-file", str(ready), *extra
            ),
        )
    )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None and not ready.exists():
        time.sleep(0.02)
    ok = ready.exists() and proc.poll() is None
    ready.unlink(missing_ok=True)
    if not ok and proc.poll() is None:  # too slow: it must not linger beside the next attempt
        _signal_group(proc, signal.SIGKILL)
        proc.wait()
    return ok


def start_router(
    launcher: Launcher, run: str, port: int | None = None, timeout: float = 10.0, attempts: int = 3
) -> str | None:
    """Start the run's router on a loopback port (a free one unless given); its endpoint
    once it listens, else None. A free port picked here can be taken by another run's
    router a moment later (parallel batches): then another free port is tried."""
    for attempt in range(attempts if port is None else 1):
        endpoint = f"tcp/127.0.0.1:{port or free_port()}"
        name = "router" if attempt == 0 else f"router-{attempt}"
        if launch_router(launcher, run, endpoint, name, timeout):
            if name != "router":  # the stack knows its router as "router"
                for table in (launcher.procs, launcher.specs, launcher.started_at):
                    table["router"] = table.pop(name)
                launcher._write_services()
            return endpoint
    return None


class ProcessFailure(RuntimeError):
    """A supervised process ended when it should not have."""


@dataclass
class RestartPolicy:
    """When a crashed process is started again (realtime stacks only).

    Parameters
    ----------
    first_delay : float
        Delay before the first restart, s (the issue asks for less than 0.5 s).
    factor : float
        Each further restart waits ``factor`` times longer (exponential backoff).
    max_delay : float
        Longest delay between restarts, s.
    limit : int
        Restarts allowed per process; one more crash and it has failed for good.
    stable_after : float
        A process that ran this long, s, is healthy again: its backoff starts over.
    """

    first_delay: float = 0.2
    factor: float = 2.0
    max_delay: float = 10.0
    limit: int = 5
    stable_after: float = 60.0

    def delay(self, restarts: int) -> float:
        """Delay before restart number ``restarts + 1``, s."""
        return min(self.max_delay, self.first_delay * self.factor**restarts)


class Launcher:
    """Starts processes and stops them all.

    Parameters
    ----------
    run_dir : Path
        Run folder; logs go to ``run_dir/logs``.
    grace : float
        Time between SIGTERM and SIGKILL when stopping, s.
    """

    def __init__(self, run_dir: Path, grace: float = 5.0, env: dict[str, str] | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.env = dict(env or {})  # given to every process it starts
        self.log_dir = self.run_dir / "logs"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.grace = grace
        self.procs: dict[str, subprocess.Popen] = {}
        self.specs: dict[str, ProcessSpec] = {}
        self.started_at: dict[str, float] = {}
        self._logs: list = []

    def start(self, spec: ProcessSpec) -> subprocess.Popen:
        """Start one process (its own process group, output to its log)."""
        if spec.name in self.procs:
            raise ValueError(f"process {spec.name!r} already started")
        return self._spawn(spec)

    def restart(self, name: str) -> subprocess.Popen:
        """Start a process that has ended again, from its spec (services.json is rewritten)."""
        old = self.procs[name]
        if old.poll() is None:
            raise ValueError(f"process {name!r} is still running")
        _signal_group(old, signal.SIGKILL)  # what it left in its group goes with it
        return self._spawn(self.specs[name])

    def _spawn(self, spec: ProcessSpec) -> subprocess.Popen:
        log = open(self.log_dir / f"{spec.name}.log", "ab")
        self._logs.append(log)
        env = {
            **os.environ,
            **self.env,
            **spec.env,
            "PYTHONUNBUFFERED": "1",
            PARENT_ENV: str(os.getpid()),
        }  # a service outlives no launcher, even one killed -9
        proc = subprocess.Popen(
            spec.argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, start_new_session=True
        )
        self.procs[spec.name] = proc
        self.specs[spec.name] = spec
        self.started_at[spec.name] = time.monotonic()
        self._write_services()
        return proc

    def _write_services(self) -> None:
        host = socket.gethostname()
        table = {name: {"pid": p.pid, "host": host} for name, p in self.procs.items()}
        tmp = self.run_dir / "services.json.tmp"
        tmp.write_text(json.dumps(table, indent=2) + "\n")
        tmp.replace(self.run_dir / "services.json")

    def wait(self, main: str, stop=None, poll: float = 0.05) -> int:
        """Wait until ``main`` ends (its status) or another process ends first (raise).

        ``stop`` (a threading.Event) ends the wait early; the status is then 130.
        """
        while True:
            for name, proc in self.procs.items():
                code = proc.poll()
                if code is None:
                    continue
                if name == main:
                    return code
                raise ProcessFailure(f"{name} exited with status {code} (see logs/{name}.log)")
            if stop is not None and stop.wait(poll):
                return 130
            if stop is None:
                time.sleep(poll)

    def stop(self, keep: tuple[str, ...] = (), grace: float | None = None) -> None:
        """SIGTERM every process group (but those in ``keep``), wait up to the grace period
        (``grace``, else each process's own, else the launcher's), SIGKILL the rest. With
        nothing kept the logs are closed."""
        procs = [p for name, p in self.procs.items() if name not in keep]
        for proc in reversed(procs):
            if proc.poll() is None:
                _signal_group(proc, signal.SIGTERM)
        t0 = time.monotonic()
        deadlines = {}
        for name in self.procs:
            if name not in keep:
                own = self.specs[name].grace if name in self.specs else None
                deadlines[name] = t0 + (grace if grace is not None else own if own is not None else self.grace)
        while deadlines:
            now = time.monotonic()
            for name in list(deadlines):
                proc = self.procs[name]
                if proc.poll() is not None or now >= deadlines[name]:
                    if proc.poll() is None:
                        _signal_group(proc, signal.SIGKILL)  # its grace is over
                    del deadlines[name]
            time.sleep(0.02)
        for proc in procs:
            _signal_group(proc, signal.SIGKILL)  # also reaps grandchildren left in the group
            proc.wait()
        if not keep:
            for log in self._logs:
                log.close()
            self._logs.clear()

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class Keeper:
    """Restarts the processes of a launcher that crash, by a :class:`RestartPolicy`.

    Call :meth:`poll` often (every 50 ms or so); it returns the processes that have failed
    for good (their restart limit spent). ``on_event(text)`` hears every crash and restart.
    """

    def __init__(self, launcher: Launcher, policy: RestartPolicy, names: list[str], on_event=lambda text: None) -> None:
        self.lx = launcher
        self.policy = policy
        self.names = list(names)
        self.on_event = on_event
        self.restarts: dict[str, int] = {n: 0 for n in names}
        self._due: dict[str, float] = {}
        self.failed: set[str] = set()

    def poll(self, now: float | None = None) -> set[str]:
        now = time.monotonic() if now is None else now
        for name in self.names:
            if name in self.failed:
                continue
            proc = self.lx.procs[name]
            if name in self._due:
                if now >= self._due[name]:
                    del self._due[name]
                    self.restarts[name] += 1
                    self.lx.restart(name)
                    self.on_event(
                        f"{name} restarted (restart {self.restarts[name]} of {self.policy.limit}, "
                        f"pid {self.lx.procs[name].pid})"
                    )
                continue
            code = proc.poll()
            if code is None:
                if now - self.lx.started_at[name] > self.policy.stable_after:
                    self.restarts[name] = 0
                continue
            if self.restarts[name] >= self.policy.limit:
                self.failed.add(name)
                self.on_event(f"{name} exited with status {code}: restart limit ({self.policy.limit}) reached")
                continue
            delay = self.policy.delay(self.restarts[name])
            self._due[name] = now + delay
            self.on_event(f"{name} exited with status {code}; restarting in {delay:.2f} s")
        return self.failed


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except (ProcessLookupError, PermissionError):
        pass
