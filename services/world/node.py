"""The world service: :class:`~.component.World` in its own process (``python -m shipsim.services.world``).

May touch: the command line, the scenario file it names, the component host.
"""

from __future__ import annotations

import argparse
import math

from shipsim.common import vessels
from shipsim.common.service import Hosted, UsageError, add_clock_mode, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from . import scenario as sc
from .component import World

SERVICE = World.name


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.world",
        description="World service: serves geometry, fleet and missions of a scenario, "
        "and judges clearance and contacts of every vessel.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE", help="built-in scenario or scenario file")
    p.add_argument(
        "--vessel-kind",
        choices=vessels.autonomous_names(),
        default=None,
        help="make every autonomous vessel of this kind",
    )
    p.add_argument("--seed", type=int, default=None, help="run seed instead of the scenario's")
    p.add_argument("--name", default=SERVICE, help="service name (default %(default)s)")
    add_clock_mode(p)
    p.add_argument(
        "--max-time",
        type=float,
        default=None,
        metavar="S",
        help="end the run as a timeout at this simulated time if the scenario's limit is later, s",
    )
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def hosted(argv: list[str] | None = None) -> Hosted:
    """The world component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    try:
        scenario = sc.load(args.scenario)
        if args.vessel_kind:
            scenario = scenario.with_kind(args.vessel_kind)
        if args.seed is not None:
            if args.seed < 0:
                raise sc.ScenarioError(["--seed must be >= 0"])
            scenario = scenario.with_seed(args.seed)
        if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
            raise sc.ScenarioError(["--max-time must be a positive number of seconds"])
    except sc.ScenarioError as exc:
        raise UsageError(exc.problems) from None
    return Hosted.clocked(World(scenario, args.clock_mode, args.max_time), args, name=args.name)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)
