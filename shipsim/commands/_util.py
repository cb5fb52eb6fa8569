"""What the subcommand modules share: one-line errors, id checks, generated run ids."""

from __future__ import annotations

import secrets
import sys
import time
from collections.abc import Iterable
from pathlib import Path

from shipsim.common.exit_status import ExitStatus


def error(command: str, message: str, status: ExitStatus = ExitStatus.USAGE) -> ExitStatus:
    """Print ``shipsim COMMAND: message`` (one line, stderr) and return ``status``."""
    print(f"shipsim {command}: {message}", file=sys.stderr)
    return status


def problems(lines: Iterable[str]) -> ExitStatus:
    """Print a bad input file's problems, one line each; exit status 2."""
    for line in lines:
        print(line, file=sys.stderr)
    return ExitStatus.USAGE


def bad_id(command: str, **ids: tuple[str, str | None]) -> ExitStatus | None:
    """Check every id given on a command line (``option=(what, value)``; None: not given, an
    empty string is given and invalid). Prints one line and returns 2 for the first bad one."""
    from shipsim.common.keys import InvalidIdError, check_id

    for option, (what, value) in ids.items():
        if value is None:
            continue
        try:
            check_id(value, what)
        except InvalidIdError as exc:
            return error(command, f"--{option.replace('_', '-')}: {exc}")
    return None


def new_run_id(prefix: str) -> str:
    """A fresh run id: ``<prefix>-<date>-<time>-<4 hex digits>``."""
    return f"{prefix}-{time.strftime('%Y%m%d-%H%M%S')}-{secrets.token_hex(2)}"


def load_launch(path: Path):
    """A launch file, or None after printing its problems (one line each)."""
    from shipsim.deploy import launchfile

    try:
        return launchfile.load(path)
    except launchfile.LaunchError as exc:
        problems(exc.problems)
        return None


def add_autonomy_arguments(s) -> None:
    """``--planner``, ``--governor``, ``--controller`` of ``shipsim run`` and ``shipsim batch``
    (passed to the autonomy: docs/autonomy/index.md, docs/howto/planner.md)."""
    s.add_argument(
        "--planner",
        default=None,
        metavar="NAME|MODULE:CLASS",
        help="planner of the autonomy: a built-in name (paper, the default; keep: hold course and speed, no "
        "avoidance) or the import path "
        "package.module:Class of your own (docs/howto/planner.md)",
    )
    s.add_argument(
        "--governor",
        choices=("on", "off"),
        default=None,
        help="the safety governor (default on); off, with --controller paper, is the paper's "
        "algorithm exactly as published",
    )
    s.add_argument(
        "--controller",
        choices=("paper", "smooth"),
        default=None,
        help="heading controller: paper (the PID of eqs. 17-18, the default) or smooth (setpoint "
        "filter, derivative on measurement, output rate limit)",
    )


def autonomy_choices(command: str, args) -> dict | ExitStatus:
    """The autonomy choices of ``args`` as :func:`shipsim.sim.run` takes them (``planner``,
    ``governor``, ``controller``; only those given); a planner that cannot be loaded is exit 2."""
    out: dict = {}
    if args.planner:
        from shipsim.services.autonomy import planners

        try:
            planners.resolve(args.planner)
        except ValueError as exc:
            return error(command, str(exc))
        out["planner"] = args.planner
    if args.governor is not None:
        out["governor"] = args.governor == "on"
    if args.controller is not None:
        out["controller"] = args.controller
    return out
