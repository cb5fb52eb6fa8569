"""The recorder service: subscribes to ``shipsim/<run>/**`` and writes every sample to MCAP.

May touch: the bus (raw samples in), the output file named on the command line.

Samples are queued by the Zenoh callback and written by the main thread; on SIGINT/SIGTERM
the queue is drained and the file finished (with its summary), so a clean stop loses
nothing and a crash at most the last second.

The world's served messages (geometry, fleet, missions) are published once when the world
starts; that one sample can race the world session's discovery of this subscriber. So each
time a service comes alive the recorder also queries the served keys and records what it
has not seen yet: every recording holds each served message exactly once.

Whatever arrives is recorded as sent: a payload that is no shipsim message, or whose stamp
MCAP cannot hold (its times are unsigned 64-bit nanoseconds: NaN, negative, a string, 1e11 s),
gets its receive time as publish time and is counted in health (``unrepresentable_stamps``,
``unstamped``); no payload can stop the recorder.
"""

from __future__ import annotations

import argparse
import hashlib
import queue
import threading
import sys
import time
from pathlib import Path

from shipsim.common import keys
from shipsim.common.service import EXIT_USAGE, open_bus, setup_logging, stop_event, unused_path
from shipsim.common.zenoh_config import add_bus_arguments

from shipsim.common.mcapfile import Recording
from shipsim.common.ratelimit import RateLimitedLog

SERVICE = "recorder"


class ServedOnce:
    """Remembers the served messages (key, payload digest) already recorded, so a sample
    that comes both as a publication and as a query reply is written once."""

    def __init__(self, run: str):
        geometry, fleet, missions = keys.served_any(run)
        self._exact = {geometry, fleet}
        self._mission_prefix = missions.removesuffix("*")
        self._seen: set[tuple[str, bytes]] = set()

    def is_new(self, key: str, payload: bytes) -> bool:
        """False for a served message already seen; True otherwise (and it is now seen)."""
        if key not in self._exact and not key.startswith(self._mission_prefix):
            return True
        token = (key, hashlib.blake2b(payload, digest_size=16).digest())
        if token in self._seen:
            return False
        self._seen.add(token)
        return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.recorder",
                                description="Record every message of a run into an MCAP file.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.mcap", help="recording to write")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    args = p.parse_args(argv)
    out = unused_path(args.out)  # a restart writes beside what the crashed one left
    try:
        rec = Recording(out)
    except OSError as exc:
        print(f"recorder: cannot write {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    served = ServedOnce(args.run)
    catch_up = threading.Event()

    failures = [0]
    failure_log = RateLimitedLog(log, 5.0)

    def add(key: str, data: bytes, encoding: str, log_time: int) -> None:
        # Recording.add takes any payload (an unusable stamp is recorded with its receive
        # time and counted); a bug there must still cost one message, never the recording.
        try:
            if served.is_new(key, data):
                rec.add(key, data, encoding, log_time)
        except OSError:
            raise  # the file itself failed (disk full): a restart writes beside it
        except Exception as exc:
            failures[0] += 1
            failure_log(f"could not record a message on {key[:200]}: {type(exc).__name__}: {exc}"[:500])

    try:
        bus = open_bus(args.name, args.run, args)
    except SystemExit:
        rec.close()
        raise
    try:
        bus.subscribe_raw(keys.run_all(args.run), lambda k, data, enc: inbox.put((k, data, enc, time.time_ns())))
        bus.watch_liveliness(keys.alive_any(args.run), lambda key, alive: alive and catch_up.set())
        bus.set_details(lambda: {"recorded": rec.count, "unrepresentable_stamps": rec.unrepresentable_stamps,
                                 "unstamped": rec.unstamped, "failed": failures[0]})
        bus.announce()
        log.info("recording %s to %s", keys.run_all(args.run), out)
        while not stop.is_set():
            if catch_up.is_set():
                catch_up.clear()
                for key in keys.served_any(args.run):
                    for reply in bus.query_raw(key, timeout=1.0):
                        inbox.put((*reply, time.time_ns()))
            try:
                item = inbox.get(timeout=0.2)
            except queue.Empty:
                rec.flush()
                continue
            add(*item)
        time.sleep(0.2)  # let the last samples in flight arrive
    finally:
        bus.close()
        while True:
            try:
                add(*inbox.get_nowait())
            except queue.Empty:
                break
        rec.close()
        log.info("%d messages recorded", rec.count)
    return 0
