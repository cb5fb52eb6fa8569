"""``shipsim lockstep-check``: the lockstep clock and N no-op participants as processes.

May touch: the launcher (a router, the clock, the participants), the run folder
(``logs/``, ``clock-summary.json``). Imports no service code: the clock and the no-op
participant (``shipsim.services.clock.echo``) are started by their entry points.

What it measures is what the clock protocol itself costs on this machine: ticks per
second with participants that do no work.
"""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from .launcher import Launcher, ProcessFailure, ProcessSpec, python_module, start_router


def check(
    run: str,
    run_dir: Path,
    participants: int,
    steps: int,
    dt: float,
    step_timeout: float,
    stop: threading.Event,
    say=lambda text: print(text, file=sys.stderr),
) -> tuple[ExitStatus, dict | None]:
    """Run ``steps`` ticks of ``dt`` with ``participants`` no-op participants; the exit status
    and the clock's summary (with ``run`` and ``ticks_per_second``), None if there is none.
    ``say`` gets one line per event: the start, and what failed."""

    def fail(text: str) -> None:
        say(f"shipsim lockstep-check: {text}")

    names = [f"echo{i}" for i in range(participants)]
    summary_path = run_dir / "clock-summary.json"
    with Launcher(run_dir) as launcher:
        router = start_router(launcher, run)
        if router is None:
            fail("the router did not start (see logs/router.log)")
            return ExitStatus.INFRA, None
        say(
            f"run {run}: router on {router}, clock + {len(names)} participants, {steps} steps "
            f"of {dt:g} s; logs in {run_dir}/logs"
        )
        bus_args = ["--zenoh-mode", "peer", "--connect", router]
        for n in names:
            launcher.start(
                ProcessSpec(n, python_module("shipsim.services.clock.echo", "--run", run, "--name", n, *bus_args))
            )
        clock_argv = [
            "--run",
            run,
            "--dt",
            str(dt),
            "--steps",
            str(steps),
            "--step-timeout",
            str(step_timeout),
            "--summary",
            str(summary_path),
            *bus_args,
        ]
        for n in names:
            clock_argv += ["--participant", n]
        launcher.start(ProcessSpec("clock", python_module("shipsim.services.clock", *clock_argv)))
        try:
            code = launcher.wait("clock", stop)
        except ProcessFailure as exc:
            fail(str(exc))
            return ExitStatus.INFRA, None
    if code == ExitStatus.INTERRUPTED:
        fail("interrupted")
        return ExitStatus.INTERRUPTED, None
    if not summary_path.exists():
        fail(f"the clock failed (status {code}, see {run_dir}/logs/clock.log)")
        return ExitStatus.INFRA, None
    summary = json.loads(summary_path.read_text())
    summary.update(
        run=run, ticks_per_second=summary["steps"] / summary["wall_time_s"] if summary.get("wall_time_s") else None
    )
    return (ExitStatus.OK if code == 0 else ExitStatus.INFRA), summary
