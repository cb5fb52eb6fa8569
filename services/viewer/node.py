"""The viewer service: subscribes to a run's keys and draws them with Rerun.

May touch: the bus (subscriptions and queries only: the viewer publishes nothing and is
never a lockstep participant), the Rerun sinks of :mod:`.sinks`.

Messages are queued by the Zenoh callbacks and logged by the main thread, so a slow viewer
never holds a publisher up: the lockstep chain does not wait for it. The process runs at a
lower CPU priority (``--nice``, default 10), so that on a busy machine the simulation's own
processes come first. On SIGINT/SIGTERM the
queue is drained (for at most ``--drain`` seconds), the batched track and map are logged
and the ``.rrd`` is finished. The world's served messages (geometry, fleet, missions) are
queried whenever a service comes alive, so a viewer started late still draws the map.
"""

from __future__ import annotations

import argparse
import os
import queue
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from shipsim.common import keys
from shipsim.common.component import vessel_of_the_key
from shipsim.common.messages import SERVED_MESSAGES, Clearance, Contact, Guidance, LidarScan, VesselState
from shipsim.common.stamps import StampGuard, run_origin
from shipsim.common.service import EXIT_USAGE, open_bus, setup_logging, stop_event, unused_path
from shipsim.common.zenoh_config import add_bus_arguments

from .scene import Scene
from .sinks import SinkError, open_sinks

SERVICE = "viewer"
#: How much the viewer lowers its CPU priority by default (``os.nice``): it is an observer,
#: and on a machine with few cores a lockstep run should not wait for drawing.
DEFAULT_NICE = 10
#: Vessel topics the view draws, with their message types (ticks, done and health are left out).
TOPICS = {"state": VesselState, "scan": LidarScan, "guidance": Guidance, "clearance": Clearance, "contact": Contact}


@dataclass(frozen=True)
class _Liveliness:
    """A service's liveliness token came (``alive``) or went: shown as an event."""

    service: str
    alive: bool


def _draw(scene: Scene, item) -> None:
    if isinstance(item, _Liveliness):
        scene.service_liveliness(item.service, item.alive)
    else:
        scene.handle(item)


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


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not (args.rrd or args.spawn or args.serve):
        print("viewer: nothing to show the view on: give --rrd FILE, --spawn or --serve", file=sys.stderr)
        return EXIT_USAGE
    if not 0 <= args.nice <= 19:
        print("viewer: --nice must be 0 .. 19", file=sys.stderr)
        return EXIT_USAGE
    if args.nice:
        lower_priority(args.nice)
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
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
        print(f"viewer: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if sinks.url:
        print(f"viewer: serving the web viewer at {sinks.url}", file=sys.stderr, flush=True)
        log.info("web viewer at %s", sinks.url)
    scene = Scene(sinks.stream)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    catch_up = threading.Event()
    try:
        bus = open_bus(args.name, args.run, args)
    except SystemExit:
        sinks.close()
        raise
    try:
        put = lambda key, msg: inbox.put(msg)  # noqa: E731  (a Zenoh callback: store only)
        origin = run_origin()  # a realtime run's: stamps far from its clock are not drawn
        guard = StampGuard(origin=origin) if origin is not None else None
        for topic, message_type in TOPICS.items():  # the right type on each key, of the key's vessel
            bus.subscribe(keys.any_vessel(args.run, topic), message_type, put, check=vessel_of_the_key, guard=guard)
        for key, message_type in zip(keys.served_any(args.run), SERVED_MESSAGES):
            bus.subscribe(key, message_type, put)

        def liveliness(key: str, alive: bool) -> None:  # a Zenoh callback: store only
            inbox.put(_Liveliness(str(key).rsplit("/", 2)[-2], alive))
            if alive:
                catch_up.set()

        bus.watch_liveliness(keys.alive_any(args.run), liveliness)
        bus.set_details(lambda: {"logged": scene.logged, "queued": inbox.qsize(), "vessels": len(scene.vessels)})
        bus.announce()
        while not stop.is_set():
            if catch_up.is_set():
                catch_up.clear()
                for key, message_type in zip(keys.served_any(args.run), SERVED_MESSAGES):
                    for msg in bus.query(key, message_type, timeout=1.0):
                        inbox.put(msg)
            try:
                msg = inbox.get(timeout=0.2)
            except queue.Empty:
                scene.flush()  # nothing new: draw what is batched (a paused or ended run)
                continue
            _draw(scene, msg)
    finally:
        bus.close()
        t_stop = time.monotonic()
        log.info("stopping: %d messages drawn, %d queued", scene.logged, inbox.qsize())
        deadline = t_stop + args.drain
        left = 0
        while True:
            try:
                msg = inbox.get_nowait()
            except queue.Empty:
                break
            if time.monotonic() < deadline:
                _draw(scene, msg)
            else:
                left += 1
        if left:
            log.warning("%d queued messages not drawn: the drain limit (%.0f s) passed", left, args.drain)
        scene.finish()
        sinks.close()
        log.info("%d messages drawn; stopped in %.1f s", scene.logged, time.monotonic() - t_stop)
    return 0
