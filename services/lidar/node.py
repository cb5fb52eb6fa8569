"""The LiDAR service: :class:`~.component.LidarService` in its own process (``python -m shipsim.services.lidar``).

May touch: the command line, the component host.
"""

from __future__ import annotations

import argparse
import sys

from shipsim.common.service import Hosted, add_clock_mode, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from .component import LidarService

SERVICE = LidarService.name


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.lidar", description="2-D raycast LiDAR for every vessel of the world's fleet."
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    add_clock_mode(p)
    p.add_argument(
        "--world-timeout",
        type=float,
        default=60.0,
        help="longest wait for the world's geometry and fleet, s (default %(default)s)",
    )
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The LiDAR component from its command line."""
    args = build_parser().parse_args(argv)
    return Hosted.clocked(LidarService(args.clock_mode, args.world_timeout), args, name=args.name)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
