"""``shipsim replay RUN``: a run's recording drawn again, from ``RUN/recording.mcap`` alone.

May touch: the recording (read), the Rerun sinks of :mod:`.sinks`, the terminal.

The same :class:`~.scene.Scene` as the live view draws the recorded messages: the world's
served messages first (the map and the vessels), then every other message in the order it
was received. Sinks: ``--view`` (a native window where a display exists), ``--serve`` (gRPC
and the web viewer on loopback, until Ctrl-C), ``--rrd FILE``. With none given: a window
where a display exists, else ``RUN/replay.rrd``.
"""

from __future__ import annotations

import argparse
import sys
import threading
from pathlib import Path

from shipsim.common import codec
from shipsim.common.exit_status import ExitStatus
from shipsim.common.mcapfile import read
from shipsim.common.messages import SERVED_MESSAGES

EXIT_USAGE = ExitStatus.USAGE


def recorded_messages(recording: Path) -> list:
    """The decodable messages of a recording: served ones first, then the rest as received."""
    msgs = []
    for m in read(recording):
        try:
            msgs.append(codec.decode(m.data))
        except codec.DecodeError:
            continue
    return [m for m in msgs if isinstance(m, SERVED_MESSAGES)] + [m for m in msgs if not isinstance(m, SERVED_MESSAGES)]


def draw_recording(scene, recording: Path) -> int:
    """Feed a recording to ``scene``; returns the number of messages drawn."""
    for msg in recorded_messages(recording):
        scene.handle(msg)
    scene.finish()
    return scene.logged


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", type=Path, metavar="RUN", help="a run folder (runs/<run-id>) holding recording.mcap")
    p.add_argument("--view", action="store_true", help="open a native viewer window (needs a display)")
    p.add_argument("--serve", action="store_true", help="serve gRPC and the web viewer until Ctrl-C")
    p.add_argument("--bind", default="127.0.0.1", help="address to serve on (default %(default)s)")
    p.add_argument("--web-port", type=int, default=0, help="web viewer port (default: a free one)")
    p.add_argument("--grpc-port", type=int, default=0, help="gRPC port (default: a free one)")
    p.add_argument("--rrd", type=Path, metavar="FILE.rrd", help="write the view to this file")


def main(args: argparse.Namespace) -> int:
    from .scene import Scene  # Rerun is imported only when a replay runs
    from .sinks import SinkError, has_display, open_sinks

    recording = args.run_dir / "recording.mcap"
    if not recording.is_file():
        print(f"shipsim replay: no recording at {recording}", file=sys.stderr)
        return EXIT_USAGE
    view, rrd = args.view, args.rrd
    if not (view or args.serve or rrd):
        if has_display():
            view = True
        else:
            rrd = args.run_dir / "replay.rrd"
            print(
                f"shipsim replay: no display here; writing {rrd} (open it with `rerun {rrd}`, "
                f"or use --serve for the web viewer)",
                file=sys.stderr,
            )
    try:
        sinks = open_sinks(
            "shipsim",
            args.run_dir.name,
            rrd=rrd,
            spawn=view,
            serve=args.serve,
            bind=args.bind,
            grpc_port=args.grpc_port,
            web_port=args.web_port,
        )
    except (SinkError, OSError) as exc:
        print(f"shipsim replay: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:
        n = draw_recording(Scene(sinks.stream), recording)
        print(f"shipsim replay: {n} messages drawn" + (f" into {rrd}" if rrd else ""), file=sys.stderr)
        if args.serve:
            print(f"shipsim replay: serving at {sinks.url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
            stop = threading.Event()
            try:
                stop.wait()
            except KeyboardInterrupt:
                pass
    finally:
        sinks.close()
    return ExitStatus.OK
