"""``shipsim status``: the services alive on a shipsim network (the work is
:mod:`shipsim.deploy.status`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from ._util import bad_id, error, load_launch

HELP = "list the services alive on a shipsim network"
DESCRIPTION = (
    "Query every service's health through a router and print a table (run, "
    "service, state, pid, uptime, counters). Exit 0 if any answered, 1 if none, "
    "3 if the network cannot be reached."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "launch", type=Path, nargs="?", metavar="LAUNCH", help="launch file: its router endpoint and run id are used"
    )
    p.add_argument(
        "--connect",
        default=None,
        metavar="ENDPOINT",
        help="router to ask (default: the launch file's, else where the Zenoh config file connects, "
        "else tcp/127.0.0.1:7447)",
    )
    p.add_argument("--run", default=None, help="only this run (default: every run)")
    p.add_argument(
        "--zenoh-config",
        default=None,
        metavar="FILE",
        help="join with this Zenoh json5 file, where it connects (a secure network: an identity that "
        "may listen; default: the launch file's observer_config)",
    )
    p.add_argument("--timeout", type=float, default=2.0, metavar="S", help="how long to wait for answers")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from shipsim.common.zenoh_config import ConfigError
    from shipsim.deploy import status

    if (bad := bad_id("status", run=("run id", args.run))) is not None:
        return bad
    if args.connect is not None and "/" not in args.connect:
        return error("status", f"--connect {args.connect!r} is not an endpoint of the form proto/host:port")
    run_id, connect, config = args.run, args.connect, args.zenoh_config
    if args.launch:
        launch = load_launch(args.launch)
        if launch is None:
            return ExitStatus.USAGE
        run_id = run_id if run_id is not None else launch.run
        of_launch = status.target_of_launch(launch)
        connect, config = connect or of_launch.connect, config or of_launch.config_file
    if config and not Path(config).is_file():
        return error("status", f"zenoh config file {config} does not exist")
    where = status.Target(connect, config)
    try:
        rows = status.collect(where, run_id, timeout=args.timeout)
    except ConfigError as exc:
        return error("status", str(exc))
    except status.Unreachable as exc:
        return error("status", str(exc), ExitStatus.INFRA)
    if args.json:
        print(json.dumps(rows, indent=2))
    elif rows:
        print(status.table(rows))
    else:
        error("status", f"nothing answered through {where}" + (f" for run {run_id!r}" if run_id else ""))
    return ExitStatus.OK if rows else ExitStatus.GOAL_NOT_MET
