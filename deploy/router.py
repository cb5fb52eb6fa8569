"""The Zenoh router of a shipsim network: a Python session in router mode (no zenohd here).

May touch: the bus (for its health queryable and liveliness token).

``python -m shipsim.deploy.router --listen tcp/127.0.0.1:7447`` routes until SIGINT/SIGTERM.

With access control in its configuration (``deploy/zenoh/secure-router.json5``) the router
logs the operations it denies, at a bounded rate (``--denial-interval``, default 10 s: the
first at once, then one summary line per interval naming who, what and where, with counts),
so an operator sees an attack or a misconfiguration. Zenoh only traces access-control
decisions, one line per message (see :mod:`.acl_log`): the router turns that trace on for
the access-control module alone and reads it through a pipe on its stdout; every other
zenoh log line passes through unchanged. A ``RUST_LOG`` in the environment wins (then
zenoh prints what it asks for, and nothing is summarised).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading

import zenoh

from shipsim.common.exit_status import ExitStatus
from shipsim.common.service import open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import DEFAULT_ROUTER_ENDPOINT, add_bus_arguments, bus_config_from_args

from .acl_log import ACL_LOG_FILTER, DenialParser, DenialReport, relevant


def _access_control_enabled(args) -> bool:
    try:
        return bus_config_from_args(args).build().get_json("access_control/enabled") == "true"
    except Exception:  # an unusable configuration: open_bus says so
        return False


def watch_denials(log: logging.Logger, interval: float) -> DenialReport:
    """Send zenoh's log (it writes to stdout) through a pipe: access-control lines feed a
    :class:`DenialReport`, the others go on to the real stdout. Call before any session."""
    sys.stdout.flush()
    r, w = os.pipe()
    out = os.dup(1)
    os.dup2(w, 1)
    os.close(w)
    sys.stdout = os.fdopen(os.dup(out), "w", buffering=1)  # Python's own prints skip the pipe
    zenoh.init_log_from_env_or(ACL_LOG_FILTER)
    report, parser = DenialReport(log, interval), DenialParser()

    def pump() -> None:
        with os.fdopen(r, "rb") as lines:
            for raw in lines:
                if b"access_control" not in raw:
                    os.write(out, raw)
                    continue
                line = raw.decode("utf-8", "replace")
                if relevant(line) and (denial := parser.feed(line)) is not None:
                    report.add(denial)

    threading.Thread(target=pump, name="acl-log", daemon=True).start()
    return report


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.deploy.router",
        description=f"Zenoh router for shipsim (default listen {DEFAULT_ROUTER_ENDPOINT}).",
    )
    p.add_argument("--run", default="shipsim", help="run id whose svc/router/health this router serves")
    p.add_argument("--log-level", default="INFO", help="log level (default %(default)s)")
    p.add_argument(
        "--ready-file",
        default=None,
        metavar="FILE",
        help="write FILE once the router listens (a launcher waits for it: a port taken by "
        "another process is then told apart from this router's)",
    )
    p.add_argument(
        "--denial-interval",
        type=float,
        default=10.0,
        metavar="S",
        help="with access control: log denied operations at most once per S seconds "
        "(default %(default)s; 0: not at all)",
    )
    add_bus_arguments(p, default_mode="router")
    args = p.parse_args(argv)
    log = setup_logging("router", args.log_level)
    stop = stop_event()
    report = None
    if args.denial_interval > 0 and "RUST_LOG" not in os.environ and _access_control_enabled(args):
        report = watch_denials(log, args.denial_interval)
    bus = open_bus("router", args.run, args)
    try:
        bus.announce()
        log.info("routing on %s", ", ".join(args.listen or [DEFAULT_ROUTER_ENDPOINT]))
        if args.ready_file:
            with open(args.ready_file, "w") as f:
                f.write(f"{os.getpid()}\n")
        while not stop.wait(1.0):
            if report is not None:
                report.flush()
    finally:
        bus.close()
        if report is not None:
            report.flush(force=True)
    return ExitStatus.OK


if __name__ == "__main__":
    raise SystemExit(main())
