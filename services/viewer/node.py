"""The viewer service: :class:`~.component.Viewer` in its own process (``python -m shipsim.services.viewer``).

May touch: the command line, the Rerun sinks of :mod:`.sinks`, this process's CPU priority,
the component host.

Messages are decoded by the Zenoh callbacks and queued for the host's thread, which draws
them, so a slow viewer never holds a publisher up: the lockstep chain does not wait for it.
The process runs at a lower CPU priority (``--nice``, default 10), so that on a busy machine
the simulation's own processes come first. On SIGINT/SIGTERM what is still queued is drawn
(for at most ``--drain`` seconds), the batched track and map are logged and the ``.rrd`` is
finished.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from shipsim.common import keys
from shipsim.common.service import Hosted, UsageError, service_main, unused_path
from shipsim.common.stamps import run_origin
from shipsim.common.zenoh_config import add_bus_arguments

from .component import TOPICS, Viewer  # noqa: F401  (TOPICS: part of this module's API)

SERVICE = Viewer.name
#: How much the viewer lowers its CPU priority by default (``os.nice``): it is an observer,
#: and on a machine with few cores a lockstep run should not wait for drawing.
DEFAULT_NICE = 10


def lower_priority(n: int) -> None:
    """Lower this process's CPU priority by ``n``: niceness is per thread on Linux, so the
    threads that importing Rerun already started are lowered too (threads started later,
    Zenoh's among them, inherit it)."""
    os.nice(n)
    prio = os.getpriority(os.PRIO_PROCESS, 0)
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:  # not Linux: the process-wide nice is all there is
        return
    for tid in tids:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, prio)
        except OSError:
            pass  # a thread that ended meanwhile


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.viewer",
        description="Draw a run live with Rerun: write an .rrd, open a viewer window, "
        "or serve the web viewer on loopback.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="write the view to this file")
    p.add_argument("--spawn", action="store_true", help="open a native viewer window (needs a display)")
    p.add_argument("--serve", action="store_true", help="serve gRPC and the web viewer (prints the URL)")
    p.add_argument("--bind", default="127.0.0.1", help="address to serve on (default %(default)s: this machine only)")
    p.add_argument("--grpc-port", type=int, default=0, help="gRPC port when serving (default: a free one)")
    p.add_argument("--web-port", type=int, default=0, help="web viewer port when serving (default: a free one)")
    p.add_argument(
        "--drain",
        type=float,
        default=30.0,
        metavar="S",
        help="at stop, seconds allowed to log what is still queued (default %(default)s)",
    )
    p.add_argument(
        "--nice",
        type=int,
        default=DEFAULT_NICE,
        metavar="N",
        help="lower this process's CPU priority by N, 0 .. 19 (default %(default)s): the view takes "
        "what the simulation leaves, and catches up when it can",
    )
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The viewer component from its command line, its sinks open (closed with it)."""
    args = parser().parse_args(argv)
    if not (args.rrd or args.spawn or args.serve):
        raise UsageError(["viewer: nothing to show the view on: give --rrd FILE, --spawn or --serve"])
    if not 0 <= args.nice <= 19:
        raise UsageError(["viewer: --nice must be 0 .. 19"])
    if args.drain < 0:
        raise UsageError(["viewer: --drain must be >= 0"])
    from .scene import LIVE_LAG, LOCKSTEP_LAG, Scene  # Rerun is imported only here
    from .sinks import SinkError, open_sinks

    if args.nice:
        lower_priority(args.nice)
    try:
        keys.check_id(args.run, "run id")
        rrd = unused_path(args.rrd) if args.rrd else None  # a restart writes beside the first file
        sinks = open_sinks(
            "shipsim",
            args.run,
            rrd=rrd,
            spawn=args.spawn,
            serve=args.serve,
            bind=args.bind,
            grpc_port=args.grpc_port,
            web_port=args.web_port,
        )
    except (SinkError, keys.InvalidIdError, OSError) as exc:
        raise UsageError([f"viewer: {exc}"]) from None
    if sinks.url:
        print(f"viewer: serving the web viewer at {sinks.url}", file=sys.stderr, flush=True)
    realtime = run_origin() is not None  # a realtime run's origin: stamps far from its clock are not drawn
    return Hosted(
        Viewer(Scene(sinks.stream, live_lag=LIVE_LAG if realtime else LOCKSTEP_LAG), sinks),
        args.run,
        args,
        name=args.name,
        strict=False,
        realtime=realtime,
        drain=args.drain,
    )


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
