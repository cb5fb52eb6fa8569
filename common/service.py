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


def open_bus(service: str, run: str, args):
    """Open a service's :class:`~shipsim.common.bus.Bus` from its parsed command line (the
    options of :func:`~shipsim.common.zenoh_config.add_bus_arguments`), or exit with status
    2 and one line if the run id, service name or Zenoh configuration is unusable."""
    from .bus import Bus
    from .keys import InvalidIdError
    from .zenoh_config import ConfigError, bus_config_from_args

    try:
        return Bus(service, run, bus_config_from_args(args))
    except (InvalidIdError, ConfigError) as exc:
        print(f"{service}: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE) from None
    except Exception as exc:  # zenoh refused the configuration (bad endpoint, unreadable TLS file...)
        print(f"{service}: cannot open the Zenoh session: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE) from None


def stop_event() -> threading.Event:
    """An event set by SIGINT or SIGTERM (call from the main thread)."""
    stop = threading.Event()

    def handler(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop
