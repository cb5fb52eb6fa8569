"""The ROS 2 service: :class:`~.component.Ros2Bridge` in its own process
(``python -m shipsim.services.ros2``).

May touch: the command line, the component host.
"""

from __future__ import annotations

import argparse
import sys

from shipsim.common.service import Hosted, UsageError, add_clock_mode, service_main
from shipsim.common.zenoh_config import add_bus_arguments

SERVICE = "ros2"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.ros2",
        description="Every vessel of a run a ROS 2 node over rmw_zenoh (no ROS install, no bridge): "
        "/<vid>/scan, /<vid>/odom, /tf, /tf_static, /clock, and with --cmd-vel /<vid>/cmd_vel in.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--domain", type=int, default=0, help="ROS 2 domain id, ROS_DOMAIN_ID (default %(default)s)")
    p.add_argument(
        "--cmd-vel",
        action="store_true",
        help="take geometry_msgs/Twist on /<vid>/cmd_vel as set-points for the autonomy in set-point mode (realtime)",
    )
    add_clock_mode(p)
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The ROS 2 component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    if not 0 <= args.domain <= 232:
        raise UsageError([f"ros2: --domain must be 0 .. 232, got {args.domain}"])
    if args.cmd_vel and args.clock_mode != "realtime":
        raise UsageError(["ros2: --cmd-vel needs --mode realtime (in lockstep the ROS side only watches)"])
    try:
        from .component import Ros2Bridge
    except ImportError as exc:
        raise UsageError([f"ros2: needs the ros2 extra (pip install 'shipsim[ros2]'): {exc}"]) from None
    return Hosted(
        Ros2Bridge(args.domain, commands=args.cmd_vel),
        args.run,
        args,
        name=args.name,
        strict=False,
        realtime=args.clock_mode == "realtime",
    )


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)


if __name__ == "__main__":
    sys.exit(main())
