"""The autonomy service: :class:`~.component.Autonomy` in its own process (``python -m shipsim.services.autonomy``).

May touch: the command line, the parameter files it names, the component host.
"""

from __future__ import annotations

import argparse

from shipsim.common import keys, vessels
from shipsim.common.paramfile import ParamsError, parse_overrides
from shipsim.common.service import Hosted, UsageError, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from . import params as ap
from . import planners
from .component import Autonomy

SERVICE = Autonomy.name


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.autonomy",
                                description="Autonomy: LiDAR cost-function avoidance (planner 'paper'), PID heading "
                                            "control and waypoint following for the given vessels.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--vessel", action="append", required=True, metavar="ID", help="vessel to pilot (repeatable)")
    p.add_argument("--planner", default=None, help=f"planner by name (default: the parameter file's; "
                                                     f"known: {', '.join(sorted(planners.PLANNERS))})")
    p.add_argument("--params", default=None, metavar="FILE",
                   help="autonomy parameter file (default: the vessel kind's, e.g. data/paper_onrt.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one autonomy parameter")
    p.add_argument("--lidar-rate", type=float, default=10.0, help="LiDAR rate for staleness, Hz (default %(default)s)")
    p.add_argument("--rate", type=float, default=10.0, help="realtime control rate, Hz (default %(default)s)")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    p.add_argument("--mode", dest="clock_mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--setpoint", action="store_true",
                   help="realtime: set-point mode, no planner: follow SetPoint messages on vessel/<vid>/setpoint "
                        "(speed, yaw rate; e.g. a ROS 2 cmd_vel through the ros2 service) with the PID and "
                        "allocation; no fresh set-point stops the vessel")
    p.add_argument("--mission-timeout", type=float, default=60.0, help="longest wait for each mission, s")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The autonomy component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    try:
        for vid in args.vessel:
            keys.check_id(vid, "vessel id")
        overrides = parse_overrides(args.set)
        if args.planner and args.planner not in planners.PLANNERS:
            raise ValueError(f"unknown planner {args.planner!r}; one of {', '.join(sorted(planners.PLANNERS))}")
        if args.setpoint and args.clock_mode != "realtime":
            raise ValueError("--setpoint needs --mode realtime")
        if not (0 < args.lidar_rate < float("inf") and 0 < args.rate < float("inf")):
            raise ValueError("--lidar-rate and --rate must be finite and > 0")
        for kind in vessels.autonomous_names():  # a bad override or file is a usage error now, not mid-run
            try:
                ap.load(kind, args.params, {**overrides, **({"planner": args.planner} if args.planner else {})})
            except ParamsError as exc:
                if args.params or overrides:
                    raise ValueError(str(exc)) from None
    except (ValueError, ParamsError) as exc:
        raise UsageError([f"autonomy: {exc}"]) from None
    node = Autonomy(args.vessel, args.clock_mode, lidar_rate=args.lidar_rate, rate=args.rate, overrides=overrides,
                    params_file=args.params, planner=args.planner, mission_timeout=args.mission_timeout,
                    setpoint=args.setpoint)
    return Hosted(node, args.run, args, name=args.name, strict=args.clock_mode == "lockstep",
                  realtime=args.clock_mode == "realtime")


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)
