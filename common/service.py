"""Process plumbing shared by every service entry point: logging and clean stops.

May touch: signal, logging, sys.

Zenoh's threads are not daemons, so ``atexit`` is not enough: a service turns SIGINT and
SIGTERM into a :class:`threading.Event` that its main loop watches, then closes its bus in a
``finally`` block.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading

#: Exit status of a service or run: infrastructure failure (design: lockstep timeout,
#: a service died for good).
EXIT_INFRA = 3
#: Exit status for bad usage or a bad input file.
EXIT_USAGE = 2


def setup_logging(service: str, level: str = "INFO") -> logging.Logger:
    """Log to stderr as ``<time> <service> <LEVEL> <message>``."""
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO),
        format=f"%(asctime)s {service} %(levelname)s %(message)s",
        stream=sys.stderr,
    )
    return logging.getLogger(f"shipsim.{service}")


def stop_event() -> threading.Event:
    """An event set by SIGINT or SIGTERM (call from the main thread)."""
    stop = threading.Event()

    def handler(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop
