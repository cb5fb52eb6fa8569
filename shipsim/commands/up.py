"""``shipsim up LAUNCH``: a stack from a launch file until Ctrl-C (the work is
:func:`shipsim.deploy.up.up`)."""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from ._util import load_launch

HELP = "run a stack from a launch file until Ctrl-C (hardware in the loop)"
DESCRIPTION = (
    "Start the router and every local service of a launch file (TOML; see "
    "deploy/launch/), await the ones on other hosts, restart crashed services "
    "with backoff, and run until Ctrl-C. Exit 0 when stopped, 2 bad launch file, "
    "3 a service failed for good."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("launch", type=Path, metavar="LAUNCH", help="launch file, e.g. deploy/launch/scenario1.toml")


def run(args: argparse.Namespace) -> int:
    from shipsim.deploy.up import up

    launch = load_launch(args.launch)
    if launch is None:
        return ExitStatus.USAGE
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return up(launch, stop=stop)
