"""The recorder service: subscribes to ``shipsim/<run>/**`` and writes every sample to MCAP.

May touch: the bus (raw samples in), the output file named on the command line.

Samples are queued by the Zenoh callback and written by the main thread; on SIGINT/SIGTERM
the queue is drained and the file finished (with its summary), so a clean stop loses
nothing and a crash at most the last second.
"""

from __future__ import annotations

import argparse
import queue
import sys
import time
from pathlib import Path

from shipsim.common import keys
from shipsim.common.service import EXIT_USAGE, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments

from .mcapfile import Recording

SERVICE = "recorder"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.recorder",
                                description="Record every message of a run into an MCAP file.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.mcap", help="recording to write")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    try:
        rec = Recording(args.out)
    except OSError as exc:
        print(f"recorder: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    try:
        bus = open_bus(args.name, args.run, args)
    except SystemExit:
        rec.close()
        raise
    try:
        bus.subscribe_raw(keys.run_all(args.run), lambda k, data, enc: inbox.put((k, data, enc, time.time_ns())))
        bus.set_details(lambda: {"recorded": rec.count})
        bus.announce()
        log.info("recording %s to %s", keys.run_all(args.run), args.out)
        while not stop.is_set():
            try:
                item = inbox.get(timeout=0.2)
            except queue.Empty:
                rec.flush()
                continue
            rec.add(*item)
        time.sleep(0.2)  # let the last samples in flight arrive
    finally:
        bus.close()
        while True:
            try:
                rec.add(*inbox.get_nowait())
            except queue.Empty:
                break
        rec.close()
        log.info("%d messages recorded", rec.count)
    return 0
