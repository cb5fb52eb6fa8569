"""``shipsim up LAUNCH``: run a stack from a launch file with no scenario end, until Ctrl-C
(hardware in the loop: some services may run on other hosts, or be real hardware).

May touch: the launcher, the bus (as an observer of liveliness), the run folder
(``logs/``, ``services.json``). Imports no service code.

Order: the router, then every local entry in file order; readiness is each service's
liveliness token. Entries on other hosts are not started: their liveliness is awaited and
reported. A local service that crashes is restarted by the file's [restart] policy (first
restart within 0.5 s, then exponential backoff, then a limit); one that spends its limit
stops the stack with exit 3. SIGINT/SIGTERM stop everything with no orphan.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.exit_status import ExitStatus
from shipsim.common.stamps import ORIGIN_ENV
from shipsim.common.zenoh_config import BusConfig

from .launcher import Keeper, Launcher, ProcessSpec, RestartPolicy, launch_router
from .launchfile import LaunchFile, argv_of, group_argv

EXIT_OK, EXIT_INFRA = ExitStatus.OK, ExitStatus.INFRA  # the names this module had


def connect_endpoint(listen: str) -> str:
    """The endpoint to reach, from this host, a router listening on ``listen`` (every
    interface: loopback)."""
    proto, _, rest = listen.partition("/")
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    here = "127.0.0.1" if host in ("0.0.0.0", "::", "") else host
    shown = f"[{here}]" if ":" in here else here
    return f"{proto}/{shown}:{port}"


def up(
    launch: LaunchFile,
    *,
    stop: threading.Event,
    say=lambda text: print(text, file=sys.stderr, flush=True),
    ready_timeout: float = 60.0,
) -> int:
    """Run the stack until ``stop`` is set; the exit status (0 stopped, 3 a service failed)."""
    run_dir = Path(launch.out) / launch.run
    r = launch.restart
    policy = RestartPolicy(first_delay=r.first_delay_s, factor=r.backoff, max_delay=r.max_delay_s, limit=r.limit)
    connect = connect_endpoint(launch.router.listen)
    env = {ORIGIN_ENV: repr(time.time())} if launch.mode == "realtime" else None  # see common.stamps
    with Launcher(run_dir, grace=5.0, env=env) as lx:
        if not launch_router(
            lx, launch.run, launch.router.listen, timeout=15.0, zenoh_config=launch.router.zenoh_config
        ):
            say(f"shipsim up: the router did not start on {launch.router.listen} (see {run_dir}/logs/router.log)")
            return EXIT_INFRA
        with Bus("up", launch.run, BusConfig.joining(connect, launch.observer_config)) as bus:
            alive: set[str] = set()
            lock = threading.Lock()

            def on_alive(key: str, up_: bool) -> None:
                name = keys.service_of_alive_key(key) or ""
                with lock:
                    (alive.add if up_ else alive.discard)(name)

            bus.watch_liveliness(keys.alive_any(launch.run), on_alive)
            local = [s for s in launch.services if s.local]
            env = {"SHIPSIM_RUN": launch.run, "SHIPSIM_CONNECT": connect}
            for spec in local:
                if spec.process is None:
                    lx.start(ProcessSpec(spec.label, argv_of(spec, launch, connect, sys.executable), env=env))
                elif spec.process not in lx.procs:  # its entries composed in one process
                    group = [s for s in local if s.process == spec.process]
                    lx.start(
                        ProcessSpec(
                            spec.process, group_argv(spec.process, group, launch, connect, sys.executable), env=env
                        )
                    )
            processes = list(dict.fromkeys(s.process or s.label for s in local))
            deadline = time.monotonic() + ready_timeout
            while time.monotonic() < deadline and not stop.is_set():
                with lock:  # a `command` entry is ready once running: it may have no token
                    missing = [s.label for s in local if s.label not in alive and s.command is None]
                dead = [p for p in processes if lx.procs[p].poll() is not None]
                if not missing or dead:
                    break
                time.sleep(0.05)
            if stop.is_set():
                say("shipsim up: stopped while starting")
                return EXIT_OK
            if dead or missing:
                for name in dead or missing:
                    say(f"shipsim up: {name} did not come up (see {run_dir}/logs/{name}.log)")
                return EXIT_INFRA
            bus.announce()
            say(
                f"shipsim up: run {launch.run!r}, router {launch.router.listen}, "
                f"{len(local)} local services alive; services.json in {run_dir}; Ctrl-C stops"
            )
            for spec in launch.services:
                if not spec.local:
                    say(f"  waiting for {spec.label} on {spec.host} (not started here)")
            restarted = [p for p in processes if all(s.restart for s in local if (s.process or s.label) == p)]
            keeper = Keeper(lx, policy, ["router"] + restarted, on_event=lambda text: say(f"shipsim up: {text}"))
            seen = set(alive)
            fixed = [p for p in processes if p not in restarted]
            while not stop.wait(0.05):
                failed = keeper.poll() | {n for n in fixed if lx.procs[n].poll() is not None}
                if failed:
                    say(f"shipsim up: {', '.join(sorted(failed))} failed for good; stopping the stack")
                    return EXIT_INFRA
                with lock:
                    now = set(alive)
                for name in sorted(now - seen):
                    say(f"shipsim up: {name} is alive")
                for name in sorted(seen - now):
                    say(f"shipsim up: {name} is gone")
                seen = now
    say("shipsim up: stopped")
    return EXIT_OK
