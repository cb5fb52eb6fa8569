"""The recorder service: :class:`~.component.Recorder` in its own process (``python -m shipsim.services.recorder``).

May touch: the command line, the output file it names, the component host.

On SIGINT/SIGTERM the samples still in flight are taken for a moment and the file finished
(with its summary), so a clean stop loses nothing and a crash at most the last second.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shipsim.common.mcapfile import Recording
from shipsim.common.service import Hosted, UsageError, service_main, unused_path
from shipsim.common.zenoh_config import add_bus_arguments

from .component import Recorder, ServedOnce  # noqa: F401  (ServedOnce: part of this module's API)

SERVICE = Recorder.name


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.recorder", description="Record every message of a run into an MCAP file."
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.mcap", help="recording to write")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The recorder component from its command line, its file open (closed with it)."""
    args = build_parser().parse_args(argv)
    out = unused_path(args.out)  # a restart writes beside what the crashed one left
    try:
        rec = Recording(out)
    except OSError as exc:
        raise UsageError([f"recorder: cannot write {args.out}: {exc.strerror or exc}"]) from None
    return Hosted(Recorder(rec), args.run, args, name=args.name, strict=False, linger=0.2)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
