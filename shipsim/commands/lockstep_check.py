"""``shipsim lockstep-check``: what the lockstep clock protocol costs on this machine
(the work is :func:`shipsim.deploy.lockstep_check.check`)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from ._util import bad_id, error, new_run_id

HELP = "run the lockstep clock with no-op participants as separate processes"
DESCRIPTION = (
    "Start a Zenoh router, the lockstep clock and N participants that do no work, each "
    "as its own process on loopback; run the given steps and print a JSON summary "
    "(steps, wall time, ticks per second, real-time factor at --dt). Measures what the "
    "clock protocol itself costs on this machine."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--participants", type=int, default=3, help="number of participants (default %(default)s)")
    p.add_argument("--steps", type=int, default=1000, help="steps to run (default %(default)s)")
    p.add_argument("--dt", type=float, default=0.1, help="control period, s (default %(default)s)")
    p.add_argument("--step-timeout", type=float, default=5.0, help="lockstep step timeout, s (default %(default)s)")
    p.add_argument("--run", default=None, help="run id (default: generated)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR", help="runs folder (default ./runs)")


def run(args: argparse.Namespace) -> int:
    from shipsim.deploy.lockstep_check import check

    if args.participants < 1 or args.steps < 1 or args.dt <= 0:
        return error("lockstep-check", "--participants and --steps must be >= 1, --dt > 0")
    if (status := bad_id("lockstep-check", run=("run id", args.run))) is not None:
        return status
    run_id = args.run if args.run is not None else new_run_id("check")
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    status, summary = check(
        run_id,
        (args.out or Path("runs")) / run_id,
        args.participants,
        args.steps,
        args.dt,
        args.step_timeout,
        stop,
        say=lambda text: print(text, file=sys.stderr),
    )
    if summary is not None:
        print(json.dumps(summary, indent=2))
        if status != ExitStatus.OK:
            error("lockstep-check", str(summary.get("error")))
    return status
