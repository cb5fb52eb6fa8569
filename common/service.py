"""Process plumbing shared by every service entry point: logging and clean stops.

May touch: signal, logging, sys.

Zenoh's threads are not daemons, so ``atexit`` is not enough: a service turns SIGINT and
SIGTERM into a :class:`threading.Event` that its main loop watches, then closes its bus in a
``finally`` block.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from .exit_status import ExitStatus

#: Exit status of a service or run: infrastructure failure (a lockstep timeout, a service
#: died for good).
EXIT_INFRA = ExitStatus.INFRA
#: Exit status for bad usage or a bad input file.
EXIT_USAGE = ExitStatus.USAGE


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


#: The clock modes a service runs in (``--mode``): stepped by the lockstep clock, or paced by the wall clock.
CLOCK_MODES = ("lockstep", "realtime")


def add_clock_mode(p) -> None:
    """The ``--mode`` option of a service that takes part in the run's clock (``args.clock_mode``)."""
    p.add_argument(
        "--mode", dest="clock_mode", choices=CLOCK_MODES, default="lockstep", help="clock mode (default %(default)s)"
    )


class UsageError(ValueError):
    """Bad usage of a service's command line: one line per problem (exit status 2)."""

    def __init__(self, lines: list[str]) -> None:
        super().__init__("\n".join(lines))
        self.lines = lines


@dataclass
class Hosted:
    """A component built from a service's command line, with how to host it."""

    component: object
    run: str
    args: object
    """The parsed command line (bus options, ``--log-level``)."""
    name: str | None = None
    strict: bool = True
    linger: float = 0.0
    realtime: bool = False
    """Paced by the wall clock: implausible stamps are rejected (:mod:`.stamps`)."""
    drain: float = 0.0
    """After a stop, deliver what is already queued for at most this long, s (the viewer)."""

    @classmethod
    def clocked(cls, component, args, **options) -> Hosted:
        """``component`` hosted as its ``--mode`` (:func:`add_clock_mode`) says: in lockstep
        every unusable message is rejected strictly, in realtime stamps are checked against
        the wall clock."""
        return cls(
            component,
            args.run,
            args,
            strict=args.clock_mode == "lockstep",
            realtime=args.clock_mode == "realtime",
            **options,
        )


def service_main(hosted, argv: list[str] | None = None) -> int:
    """The ``main`` of a service: ``hosted(argv)`` builds its component from the command line
    (raising :class:`UsageError`), and it is served alone in this process."""
    try:
        h = hosted(argv)
    except UsageError as exc:
        for line in exc.lines:
            print(line, file=sys.stderr)
        return EXIT_USAGE
    return serve_component(
        h.component, h.run, h.args, name=h.name, strict=h.strict, linger=h.linger, realtime=h.realtime, drain=h.drain
    )


def serve_component(
    component,
    run: str,
    args,
    *,
    name: str | None = None,
    strict: bool = True,
    linger: float = 0.0,
    realtime: bool = False,
    drain: float = 0.0,
) -> int:
    """Host one component in this process on the Zenoh network until SIGINT/SIGTERM (or
    until it finishes, like the lockstep clock): the body of every service's ``main``.

    ``args`` are the parsed options of
    :func:`~shipsim.common.zenoh_config.add_bus_arguments` and ``--log-level``. Exit status
    2 for an unusable run id, name or Zenoh configuration; 3 when the component cannot start
    or (``strict``: lockstep) raises; else the component's own (0 by default). ``linger``:
    after a stop, take what is still in flight for this long, s (the recorder). ``drain``:
    after a stop, deliver what is already queued for at most this long, s (the viewer).
    """
    from .host import Host, StartFailure
    from .keys import InvalidIdError
    from .zenoh_config import ConfigError, bus_config_from_args

    service = name or component.name
    log = setup_logging(service, getattr(args, "log_level", "INFO"))
    stop = stop_event()
    try:
        host = Host(run, bus_config_from_args(args), strict=strict, stop=stop, realtime=realtime)
    except Exception as exc:  # a bad id or config; zenoh refused it (bad endpoint, unreadable TLS file...)
        component.close()
        what = "" if isinstance(exc, (InvalidIdError, ConfigError)) else "cannot open the Zenoh session: "
        print(f"{service}: {what}{exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        try:
            host.add(component, service)
        except StartFailure as exc:
            if stop.is_set():
                return 0
            log.error("%s", exc)
            return exc.status
        status = host.serve()
        if host.failure is not None:
            log.error("%s", host.reason)
        driver = getattr(component, "driver", None)
        if driver is not None and (report := driver.cpu_report()):
            log.info("%s", report)
        if linger > 0:
            host.drain(linger)
        if drain > 0:
            t0 = time.monotonic()
            if left := host.drain_queued(drain):
                log.warning("%d queued messages not delivered: the drain limit (%.0f s) passed", left, drain)
            else:
                log.info("queued messages delivered in %.1f s", time.monotonic() - t0)
        return status
    finally:
        host.close()


#: Set by a launcher in its children's environment: the pid they must not outlive.
PARENT_ENV = "SHIPSIM_PARENT_PID"


def stop_event() -> threading.Event:
    """An event set by SIGINT or SIGTERM (call from the main thread), and, for a process
    started by a shipsim launcher (``SHIPSIM_PARENT_PID`` set), when that launcher is gone:
    a supervisor killed with SIGKILL cannot stop its services, so they stop themselves."""
    stop = threading.Event()

    def handler(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    if os.environ.get(PARENT_ENV, "").isdigit():
        launcher = int(os.environ[PARENT_ENV])

        def gone(parent: int) -> str | None:
            if os.getppid() != parent:  # re-parented: the process that started it died
                return f"parent (pid {parent}) gone"
            if not _alive(launcher):  # the launcher died before this process looked (a slow start)
                return f"launcher (pid {launcher}) gone"
            return None

        def watch(parent: int = os.getppid()) -> None:  # the real parent (a wrapper's child too)
            while True:
                if reason := gone(parent):
                    logging.getLogger("shipsim").warning("%s: stopping", reason)
                    stop.set()
                    return
                if stop.wait(0.5):
                    return

        threading.Thread(target=watch, name="parent-watch", daemon=True).start()
    return stop


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a zombie not yet reaped counts as gone where /proc says so)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it exists, under another user
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True  # no /proc (not Linux): kill's answer is all there is


def unused_path(path: Path) -> Path:
    """``path`` if nothing is there, else ``<stem>.1<suffix>``, ``<stem>.2<suffix>``, ...: a
    restarted writer (recorder, viewer) must never truncate what the first one wrote."""
    path = Path(path)
    n = 0
    candidate = path
    while candidate.exists() and candidate.stat().st_size > 0:
        n += 1
        candidate = path.with_name(f"{path.stem}.{n}{path.suffix}")
    return candidate
