"""The Foxglove server service: :class:`~.component.FoxgloveServer` in its own process
(``python -m shipsim.services.foxglove``).

May touch: the command line, the component host.
"""

from __future__ import annotations

import argparse
import sys

from shipsim.common.service import Hosted, UsageError, service_main
from shipsim.common.zenoh_config import add_bus_arguments

SERVICE = "foxglove"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.foxglove",
        description="Serve a run live on a Foxglove WebSocket server (open "
        "ws://HOST:PORT in Foxglove: Open connection, Foxglove WebSocket).",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--bind", default="127.0.0.1", help="address to serve on (default %(default)s)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default %(default)s; 0: a free one)")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The Foxglove server component from its command line."""
    args = build_parser().parse_args(argv)
    if not 0 <= args.port <= 65535:
        raise UsageError([f"foxglove: --port must be 0 .. 65535, got {args.port}"])
    try:
        from .component import FoxgloveServer
    except ImportError as exc:
        raise UsageError([f"foxglove: needs the foxglove extra (pip install 'shipsim[foxglove]'): {exc}"]) from None
    return Hosted(FoxgloveServer(args.bind, args.port), args.run, args, name=args.name, strict=False)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
