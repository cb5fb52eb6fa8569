"""The autonomy service: :class:`~.component.Autonomy` in its own process (``python -m shipsim.services.autonomy``).

May touch: the command line, the parameter files it names, the component host.
"""

from __future__ import annotations

import argparse

from shipsim.common import keys, vessels
from shipsim.common.paramfile import ParamsError, parse_overrides
from shipsim.common.service import Hosted, UsageError, add_clock_mode, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from . import params as ap
from . import planners
from .component import Autonomy

SERVICE = Autonomy.name


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.autonomy",
        description="Autonomy: LiDAR cost-function avoidance (planner 'paper'), PID heading "
        "control and waypoint following for the given vessels.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--vessel", action="append", required=True, metavar="ID", help="vessel to pilot (repeatable)")
    add_layer_arguments(p)
    p.add_argument(
        "--governor-params",
        default=None,
        metavar="FILE",
        help="governor parameter file (default: data/governor_<kind>.toml)",
    )
    p.add_argument(
        "--params",
        default=None,
        metavar="FILE",
        help="autonomy parameter file (default: the vessel kind's, e.g. data/paper_onrt.toml)",
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one autonomy parameter")
    p.add_argument("--lidar-rate", type=float, default=10.0, help="LiDAR rate for staleness, Hz (default %(default)s)")
    p.add_argument("--rate", type=float, default=10.0, help="realtime control rate, Hz (default %(default)s)")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    add_clock_mode(p)
    p.add_argument(
        "--setpoint",
        action="store_true",
        help="realtime: set-point mode, no planner: follow SetPoint messages on vessel/<vid>/setpoint "
        "(speed, yaw rate; e.g. a ROS 2 cmd_vel through the ros2 service) with the PID and "
        "allocation; no fresh set-point stops the vessel",
    )
    p.add_argument("--mission-timeout", type=float, default=60.0, help="longest wait for each mission, s")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def add_layer_arguments(p: argparse.ArgumentParser) -> None:
    """``--planner``, ``--governor`` and ``--controller`` (the autonomy service, ``shipsim run``,
    ``shipsim batch``)."""
    p.add_argument(
        "--planner",
        default=None,
        metavar="NAME|MODULE:CLASS",
        help=f"planner: a name ({', '.join(sorted(planners.PLANNERS))}; default: the parameter file's, "
        "paper) or the import path package.module:Class of your own (docs/howto/planner.md)",
    )
    p.add_argument(
        "--governor",
        choices=("on", "off"),
        default=None,
        help="the safety governor (default: on; off gives the paper's algorithm as published)",
    )
    p.add_argument(
        "--controller",
        choices=("paper", "smooth"),
        default=None,
        help="heading controller: paper (the PID of eqs. 17-18, the default) or smooth",
    )


def layer_overrides(args) -> dict:
    """The autonomy parameter overrides of ``--governor`` and ``--controller``."""
    out: dict = {}
    if getattr(args, "governor", None) is not None:
        out["governor"] = args.governor == "on"
    if getattr(args, "controller", None) is not None:
        out["controller"] = args.controller
    return out


def hosted(argv: list[str] | None = None) -> Hosted:
    """The autonomy component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    try:
        for vid in args.vessel:
            keys.check_id(vid, "vessel id")
        overrides = parse_overrides(args.set)
        overrides.update(layer_overrides(args))
        if args.planner:
            planners.resolve(args.planner)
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
            if args.governor_params:
                ap.load_governor(kind, args.governor_params)
    except (ValueError, ParamsError) as exc:
        raise UsageError([f"autonomy: {exc}"]) from None
    node = Autonomy(
        args.vessel,
        args.clock_mode,
        lidar_rate=args.lidar_rate,
        rate=args.rate,
        overrides=overrides,
        params_file=args.params,
        planner=args.planner,
        governor_file=args.governor_params,
        mission_timeout=args.mission_timeout,
        setpoint=args.setpoint,
    )
    return Hosted.clocked(node, args, name=args.name)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)
