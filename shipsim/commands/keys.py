"""``shipsim keys``: every Zenoh key expression, from the table in :mod:`shipsim.common.keys`."""

from __future__ import annotations

import argparse

from shipsim.common.exit_status import ExitStatus

from ._util import error

HELP = "print the key expression table"
DESCRIPTION = "Print every Zenoh key expression shipsim uses, with its message type, producers and consumers."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", default=None, help="run id to fill in")
    p.add_argument("--vessel", default=None, help="vessel id to fill in")
    p.add_argument("--service", default=None, help="service name to fill in")
    p.add_argument("--markdown", action="store_true", help="print the table as the docs' Markdown (ids not filled in)")


def run(args: argparse.Namespace) -> int:
    from shipsim.common import keys

    if args.markdown:
        print(keys.markdown_table(), end="")
        return ExitStatus.OK
    try:
        rows = keys.table(args.run, args.vessel, args.service)
    except keys.InvalidIdError as exc:
        return error("keys", str(exc))
    width = max(len(k) for k, _ in rows)
    for k, what in rows:
        print(f"{k:<{width}}  {what}")
    return ExitStatus.OK
