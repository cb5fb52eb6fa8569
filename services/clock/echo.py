"""A lockstep participant that does no work but answer the clock.

May touch: the bus, the lockstep protocol, a journal file named on the command line.

It measures what the clock protocol itself costs, and stands in for a real service in
tests. ``--work-ms`` adds a fixed compute time per step; ``--journal FILE`` appends one line
per step: ``step tick_received done_sent`` (CLOCK_MONOTONIC seconds, comparable across
processes on one host).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from shipsim.common.lockstep import Participant
from shipsim.common.messages import Tick
from shipsim.common.service import open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.clock.echo",
        description="Lockstep participant that only reports each step done.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--name", required=True, help="participant (service) name")
    p.add_argument("--work-ms", type=float, default=0.0, help="busy time per step, ms (default 0)")
    p.add_argument("--journal", type=Path, default=None, help="append 'step recv done' lines here")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    if not args.name:
        print("echo: --name must not be empty", file=sys.stderr)
        return 2
    setup_logging(args.name, args.log_level)
    stop = stop_event()
    journal = args.journal.open("a", buffering=1) if args.journal else None
    bus = open_bus(args.name, args.run, args)
    try:

        def on_tick(tick: Tick) -> None:
            received = time.monotonic()
            if args.work_ms:
                time.sleep(args.work_ms / 1000.0)
            if journal:
                journal.write(f"{tick.step} {received:.6f} {time.monotonic():.6f}\n")

        part = Participant(bus, on_tick)
        bus.announce()
        part.serve(stop)
    finally:
        bus.close()
        if journal:
            journal.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
