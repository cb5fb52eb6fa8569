"""The ``shipsim`` command: a table of subcommands (:mod:`shipsim.commands`), one module each.

May touch: argparse, the subcommand modules (each imported when its verb runs), stderr.

It holds no physics, no algorithm and no orchestration: each subcommand module handles its
arguments and calls the part that does the work. Exit status
(:class:`shipsim.common.exit_status.ExitStatus`): 0 success, 1 a run that failed its goal,
2 bad usage or bad input file, 3 infrastructure failure (a process died, a lockstep
timeout, a network that cannot be reached), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from shipsim import __version__
from shipsim.commands import COMMANDS, load
from shipsim.common.exit_status import ExitStatus
from shipsim.common.keys import table as key_table  # noqa: F401  (the key table, as before at this name)

EXIT_USAGE = ExitStatus.USAGE
EXIT_INFRA = ExitStatus.INFRA


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``shipsim`` and of every subcommand in :data:`shipsim.commands.COMMANDS`."""
    p = argparse.ArgumentParser(
        prog="shipsim",
        description="Distributed autonomous-ship navigation simulator on Eclipse Zenoh.",
        epilog="Each service also runs alone: python -m shipsim.services.<name> --help",
    )
    p.add_argument("--version", action="version", version=f"shipsim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        module = load(name)
        s = sub.add_parser(name, help=module.HELP, description=module.DESCRIPTION)
        module.add_arguments(s)
        s.set_defaults(func=module.run)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
