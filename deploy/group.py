"""A group of services composed in one process on the Zenoh network: ``python -m shipsim.deploy.group``.

May touch: the command line, the scenario file it names, the composed runner's builders,
the component host, the clock summary file it names.

The supervisor starts one of these per ``--compose`` group (``sim``: recorder, world,
dynamics, LiDAR and clock together, the autonomy under test apart). The components talk
to each other in process and to every other process over Zenoh, on the usual keys with the
usual bytes. The process ends on SIGINT/SIGTERM, or when its clock has finished the run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from shipsim.common.exit_status import ExitStatus
from shipsim.common.host import Host, StartFailure
from shipsim.common.lockstep import DEFAULT_WINDOW, MAX_WINDOW
from shipsim.common.service import setup_logging, stop_event
from shipsim.common.zenoh_config import ConfigError, add_bus_arguments, bus_config_from_args

from .composed import RunSettings, build
from .registry import SERVICES, parse_groups


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.deploy.group",
                                description="Run several services composed in one process on the Zenoh network.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--services", required=True, metavar="A,B,...", help="the services of this process")
    p.add_argument("--run-services", default=None, metavar="A,B,...",
                   help="every service of the run, in any process (the clock's participants are among them; "
                        "default: --services)")
    p.add_argument("--scenario", required=True, metavar="NAME|FILE", help="built-in scenario or scenario file")
    p.add_argument("--vessel-kind", choices=("onrt", "otter", "kvlcc2"), default=None,
                   help="make every autonomous vessel of this kind")
    p.add_argument("--seed", type=int, default=None, help="run seed instead of the scenario's")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="clock mode")
    p.add_argument("--max-time", type=float, default=None, metavar="S", help="an earlier time limit, s")
    p.add_argument("--planner", default=None, help="the autonomy's planner (default: its parameter file's)")
    p.add_argument("--window", type=int, default=DEFAULT_WINDOW, metavar="STEPS",
                   help="lockstep steps per tick (default %(default)s)")
    p.add_argument("--record", type=Path, default=None, metavar="FILE.mcap", help="the recorder's file")
    p.add_argument("--clock-summary", type=Path, default=None, metavar="FILE.json",
                   help="where the clock writes its account of the run")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from shipsim.services.world import scenario as sc

    try:
        (names,) = parse_groups([args.services])
        run_names = parse_groups([args.run_services])[0] if args.run_services else names
        if "recorder" in names and args.record is None:
            raise ValueError("the recorder needs --record FILE")
        if not 1 <= args.window <= MAX_WINDOW:
            raise ValueError(f"--window must be 1 .. {MAX_WINDOW} steps")
        if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
            raise ValueError("--max-time must be a positive number of seconds")
        scenario = sc.load(args.scenario)
        if args.vessel_kind:
            scenario = scenario.with_kind(args.vessel_kind)
        if args.seed is not None:
            scenario = scenario.with_seed(args.seed)
    except ValueError as exc:  # ScenarioError is a ValueError
        for line in getattr(exc, "problems", [str(exc)]):
            print(f"group: {line}", file=sys.stderr)
        return ExitStatus.USAGE
    settings = RunSettings(scenario=scenario, mode=args.mode, max_time=args.max_time, planner=args.planner,
                           window=args.window, record=args.record)
    if not settings.autonomous:  # nobody to pilot: no autonomy, and the clock does not wait for one
        names = tuple(n for n in names if n != "autonomy")
        run_names = tuple(n for n in run_names if n != "autonomy")
    log = setup_logging("+".join(names), args.log_level)
    stop = stop_event()
    try:
        host = Host(args.run, bus_config_from_args(args), strict=args.mode == "lockstep", stop=stop)
    except (ValueError, ConfigError) as exc:
        print(f"group: {exc}", file=sys.stderr)
        return ExitStatus.USAGE
    except Exception as exc:
        print(f"group: cannot open the Zenoh session: {exc}", file=sys.stderr)
        return ExitStatus.USAGE
    clock = None
    try:
        try:
            for name in (n for n in SERVICES if n in names):  # the registry's order: the world before its users
                component = build(name, settings, run_names)
                host.add(component)
                clock = component if name == "clock" else clock
        except StartFailure as exc:
            if stop.is_set():
                return ExitStatus.OK
            log.error("%s", exc)
            return exc.status
        status = host.serve()
        if host.failure is not None:
            log.error("%s", host.reason)
        host.drain(0.2)  # what is still in flight for the recorder
        if clock is not None and args.clock_summary:
            args.clock_summary.write_text(json.dumps(clock.summary(), indent=2) + "\n")
        return status
    finally:
        host.close()


if __name__ == "__main__":
    sys.exit(main())
