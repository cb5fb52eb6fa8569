"""The Zenoh router of a shipsim network: a Python session in router mode (no zenohd here).

May touch: the bus (for its health queryable and liveliness token).

``python -m shipsim.deploy.router --listen tcp/127.0.0.1:7447`` routes until SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import os

from shipsim.common.exit_status import ExitStatus
from shipsim.common.service import open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import DEFAULT_ROUTER_ENDPOINT, add_bus_arguments


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m shipsim.deploy.router",
                                description=f"Zenoh router for shipsim (default listen {DEFAULT_ROUTER_ENDPOINT}).")
    p.add_argument("--run", default="shipsim", help="run id whose svc/router/health this router serves")
    p.add_argument("--log-level", default="INFO", help="log level (default %(default)s)")
    p.add_argument("--ready-file", default=None, metavar="FILE",
                   help="write FILE once the router listens (a launcher waits for it: a port taken by "
                        "another process is then told apart from this router's)")
    add_bus_arguments(p, default_mode="router")
    args = p.parse_args(argv)
    log = setup_logging("router", args.log_level)
    stop = stop_event()
    bus = open_bus("router", args.run, args)
    try:
        bus.announce()
        log.info("routing on %s", ", ".join(args.listen or [DEFAULT_ROUTER_ENDPOINT]))
        if args.ready_file:
            with open(args.ready_file, "w") as f:
                f.write(f"{os.getpid()}\n")
        stop.wait()
    finally:
        bus.close()
    return ExitStatus.OK


if __name__ == "__main__":
    raise SystemExit(main())
