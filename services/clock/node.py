"""The lockstep clock process: :class:`~.component.Clock` alone (``python -m shipsim.services.clock``).

May touch: the command line, the component host, a summary file named on the command line.

Exit status: 0 when the run's steps are done (the requested ones, or up to the step at which
the world's verdict ended it) or on SIGINT/SIGTERM; 3 when a participant never comes up,
misses a step within the step timeout, or dies; the error names it. 2 for bad usage.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from shipsim.common import keys
from shipsim.common.lockstep import MAX_WINDOW
from shipsim.common.service import Hosted, UsageError, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from .component import Clock, LockstepFailure  # noqa: F401  (LockstepFailure: part of this module's API)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.clock",
        description="Lockstep clock: publishes the next tick only when every participant reported StepDone for the "
        "last step of the current one.",
    )
    p.add_argument("--run", required=True, help="run id (namespace shipsim/<run>/)")
    p.add_argument(
        "--participant",
        action="append",
        required=True,
        metavar="NAME",
        help="service that must report every step (repeatable)",
    )
    p.add_argument("--dt", type=float, default=0.1, help="control period, s (default %(default)s)")
    p.add_argument("--steps", type=int, default=None, help="stop after this many steps (default: run until stopped)")
    p.add_argument(
        "--step-timeout",
        type=float,
        default=5.0,
        help="end the run (exit 3) if a tick is not done within this, s (per step of a window when the "
        "missing participants still answer their health) (default %(default)s)",
    )
    p.add_argument(
        "--start-timeout",
        type=float,
        default=30.0,
        help="longest wait for every participant to come up, s (default %(default)s)",
    )
    p.add_argument(
        "--resend",
        type=float,
        default=0.5,
        help="re-send the current tick after this long without progress, s (default %(default)s)",
    )
    p.add_argument(
        "--window",
        type=int,
        default=1,
        metavar="STEPS",
        help=f"steps granted per tick, 1 .. {MAX_WINDOW}: fewer ticks and StepDones, same outputs "
        "(default %(default)s)",
    )
    p.add_argument("--summary", type=Path, default=None, help="write a JSON summary of the run here")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The clock component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    problems = []
    if not (math.isfinite(args.dt) and args.dt > 0):
        problems.append("--dt must be a positive number of seconds")
    if not 1 <= args.window <= MAX_WINDOW:
        problems.append(f"--window must be 1 .. {MAX_WINDOW} steps")
    if args.steps is not None and args.steps < 0:
        problems.append("--steps must be >= 0")
    for name, value in (
        ("--step-timeout", args.step_timeout),
        ("--start-timeout", args.start_timeout),
        ("--resend", args.resend),
    ):
        if not (math.isfinite(value) and value > 0):
            problems.append(f"{name} must be a positive number of seconds")
    for name in args.participant:
        try:
            keys.check_id(name, "--participant")
        except keys.InvalidIdError as exc:
            problems.append(str(exc))
    if problems:
        raise UsageError([f"clock: {line}" for line in problems])
    clock = Clock(
        args.participant,
        args.dt,
        steps=args.steps,
        window=args.window,
        step_timeout=args.step_timeout,
        start_timeout=args.start_timeout,
        resend=args.resend,
        summary_path=args.summary,
    )
    return Hosted(clock, args.run, args)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
