"""The ``shipsim`` command: dispatches to the parts; holds no physics and no algorithm.

Exit status: 0 success, 1 a run that failed its goal, 2 bad usage or bad input file,
3 infrastructure failure (a process died, a lockstep timeout).
"""

from __future__ import annotations

import argparse
import json
import secrets
import signal
import sys
import threading
import time
from pathlib import Path

from shipsim import __version__

EXIT_USAGE = 2
EXIT_INFRA = 3


def _run_id(prefix: str) -> str:
    return f"{prefix}-{time.strftime('%Y%m%d-%H%M%S')}-{secrets.token_hex(2)}"


# --------------------------------------------------------------------------- schema


def cmd_schema(args: argparse.Namespace) -> int:
    from shipsim.common.schema import write_schemas
    from shipsim.services.world.scenario import json_schema

    try:
        paths = write_schemas(args.out)
        path = args.out / "shipsim.ScenarioFile.schema.json"
        path.write_text(json.dumps(json_schema(), indent=2) + "\n")
    except OSError as exc:
        print(f"shipsim schema: cannot write {exc.filename}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    for p in [*paths, path]:
        print(p)
    return 0


# --------------------------------------------------------------------------- keys


def key_table(run: str | None = None, vid: str | None = None, svc: str | None = None) -> list[tuple[str, str]]:
    """(key expression, what travels on it) for every key of :mod:`shipsim.common.keys`;
    ids not given show as ``<run>``, ``<vid>``, ``<svc>``."""
    from shipsim.common import keys

    r, v, s = run or "R", vid or "V", svc or "S"  # placeholders are valid ids, replaced chunk-wise
    rows = [
        (keys.state(r, v), "VesselState: dynamics -> all"),
        (keys.cmd(r, v), "ActuatorCommand: autonomy (or joystick, hardware) -> dynamics"),
        (keys.scan(r, v), "LidarScan: lidar (or a real driver) -> autonomy"),
        (keys.guidance(r, v), "Guidance: autonomy -> viewer, recorder"),
        (keys.clearance(r, v), "Clearance: world -> all"),
        (keys.contact(r, v), "Contact events: world -> all"),
        (keys.geometry(r), "WorldGeometry: world queryable (and published once)"),
        (keys.fleet(r), "Fleet (vessels, start states, sensors): world queryable (and published once)"),
        (keys.mission(r, v), "Mission: world -> autonomy"),
        (keys.tick(r), "Tick: clock -> lockstep participants"),
        (keys.done(r, s), "StepDone: participant -> clock"),
        (keys.health(r, s), "Health: queryable of every service"),
        (keys.alive(r, s), "liveliness token of every service"),
    ]
    out = []
    for key, what in rows:
        parts = key.split("/")  # shipsim/<run>/...: the run is chunk 1, vessel/service chunk 3
        if run is None:
            parts[1] = "<run>"
        if len(parts) > 3 and parts[2] in ("vessel", "svc") or parts[2:4] == ["clock", "done"]:
            idx = 3 if parts[2] in ("vessel", "svc") else 4
            if parts[2] == "vessel" and vid is None:
                parts[idx] = "<vid>"
            elif parts[2] != "vessel" and svc is None:
                parts[idx] = "<svc>"
        if parts[2] == "mission" and vid is None:
            parts[3] = "<vid>"
        out.append(("/".join(parts), what))
    return out


def cmd_keys(args: argparse.Namespace) -> int:
    from shipsim.common.keys import InvalidIdError

    try:
        rows = key_table(args.run, args.vessel, args.service)
    except InvalidIdError as exc:
        print(f"shipsim keys: {exc}", file=sys.stderr)
        return EXIT_USAGE
    width = max(len(k) for k, _ in rows)
    for k, what in rows:
        print(f"{k:<{width}}  {what}")
    return 0


# --------------------------------------------------------------------------- lockstep-check


def cmd_lockstep_check(args: argparse.Namespace) -> int:
    from shipsim.common.keys import InvalidIdError, check_id
    from shipsim.deploy.launcher import Launcher, ProcessFailure, ProcessSpec, python_module, start_router

    if args.participants < 1 or args.steps < 1 or args.dt <= 0:
        print("shipsim lockstep-check: --participants and --steps must be >= 1, --dt > 0", file=sys.stderr)
        return EXIT_USAGE
    run = args.run or _run_id("check")
    try:
        check_id(run, "run id")
    except InvalidIdError as exc:
        print(f"shipsim lockstep-check: {exc}", file=sys.stderr)
        return EXIT_USAGE
    run_dir = (args.out or Path("runs")) / run
    names = [f"echo{i}" for i in range(args.participants)]
    summary_path = run_dir / "clock-summary.json"
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with Launcher(run_dir) as launcher:
        router = start_router(launcher, run)
        if router is None:
            print("shipsim lockstep-check: the router did not start (see logs/router.log)", file=sys.stderr)
            return EXIT_INFRA
        print(f"run {run}: router on {router}, clock + {len(names)} participants, {args.steps} steps "
              f"of {args.dt:g} s; logs in {run_dir}/logs", file=sys.stderr)
        bus_args = ["--zenoh-mode", "peer", "--connect", router]
        for n in names:
            launcher.start(ProcessSpec(n, python_module("shipsim.services.clock.echo", "--run", run,
                                                        "--name", n, *bus_args)))
        clock_argv = ["--run", run, "--dt", str(args.dt), "--steps", str(args.steps),
                      "--step-timeout", str(args.step_timeout), "--summary", str(summary_path), *bus_args]
        for n in names:
            clock_argv += ["--participant", n]
        launcher.start(ProcessSpec("clock", python_module("shipsim.services.clock", *clock_argv)))
        try:
            code = launcher.wait("clock", stop)
        except ProcessFailure as exc:
            print(f"shipsim lockstep-check: {exc}", file=sys.stderr)
            return EXIT_INFRA
    if code == 130:
        print("shipsim lockstep-check: interrupted", file=sys.stderr)
        return 130
    if not summary_path.exists():
        print(f"shipsim lockstep-check: the clock failed (status {code}, see {run_dir}/logs/clock.log)",
              file=sys.stderr)
        return EXIT_INFRA
    summary = json.loads(summary_path.read_text())
    summary.update(run=run, ticks_per_second=summary["steps"] / summary["wall_time_s"]
                   if summary.get("wall_time_s") else None)
    print(json.dumps(summary, indent=2))
    if code != 0:
        print(f"shipsim lockstep-check: {summary.get('error')}", file=sys.stderr)
        return EXIT_INFRA
    return 0


# --------------------------------------------------------------------------- run


def cmd_run(args: argparse.Namespace) -> int:
    from shipsim.common.keys import InvalidIdError, check_id
    from shipsim.common.lockstep import DEFAULT_WINDOW, MAX_WINDOW
    from shipsim.deploy.supervisor import RunOptions, run
    from shipsim.services.world import scenario

    try:
        sc = scenario.load(args.scenario)  # a bad file is exit 2 here, before anything starts
    except scenario.ScenarioError as exc:
        for line in exc.problems:
            print(line, file=sys.stderr)
        return EXIT_USAGE
    if args.without and args.mode != "realtime":
        print("shipsim run: --without needs --mode realtime (in lockstep every participant must answer)",
              file=sys.stderr)
        return EXIT_USAGE
    if args.seed is not None and args.seed < 0 or args.max_time is not None and not args.max_time > 0:
        print("shipsim run: --seed must be >= 0 and --max-time > 0", file=sys.stderr)
        return EXIT_USAGE
    if args.window is None:
        args.window = DEFAULT_WINDOW
    if not 1 <= args.window <= MAX_WINDOW:
        print(f"shipsim run: --window must be 1 .. {MAX_WINDOW} steps", file=sys.stderr)
        return EXIT_USAGE
    if args.view:
        from shipsim.services.viewer.sinks import has_display

        if not has_display():
            print("shipsim run: no display here (DISPLAY/WAYLAND_DISPLAY unset): no viewer window; the .rrd is "
                  "written as usual (--serve shows the live view in a browser)", file=sys.stderr)
            args.view = False
    run_id = args.run_id or _run_id(sc.name)
    try:
        check_id(run_id, "run id")
    except InvalidIdError as exc:
        print(f"shipsim run: {exc}", file=sys.stderr)
        return EXIT_USAGE
    auto = [v for v in sc.spec.vessels if v.autonomous]
    waypoints = sum(len(v.mission.waypoints) + 1 for v in auto)  # every target of every autonomous vessel
    scenario_arg = args.scenario if Path(args.scenario).exists() else sc.path
    opts = RunOptions(scenario=str(scenario_arg), vessel=args.vessel, mode=args.mode, seed=args.seed,
                      out=args.out, max_time=args.max_time, run_id=run_id, without=tuple(args.without),
                      router_port=args.router_port, view=args.view, serve=args.serve, rrd=not args.no_rrd,
                      window=args.window)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))
    try:
        status = run(opts, waypoints)
        run_dir = args.out / run_id
        if not args.no_report and (run_dir / "recording.mcap").exists():
            try:
                from shipsim.services.recorder.report import figures

                paths = figures(run_dir)
                print(f"report: {', '.join(str(p) for p in paths)}", file=sys.stderr)
            except ImportError:
                print("report skipped: needs matplotlib (pip install 'shipsim[report]')", file=sys.stderr)
        return status
    except KeyboardInterrupt:
        print("shipsim run: interrupted; everything stopped", file=sys.stderr)
        return 130
    finally:
        stop.set()


# --------------------------------------------------------------------------- up, status


def _load_launch(path: Path):
    """A launch file, or None after printing its problems (one line each)."""
    from shipsim.deploy import launchfile

    try:
        return launchfile.load(path)
    except launchfile.LaunchError as exc:
        for line in exc.problems:
            print(line, file=sys.stderr)
        return None


def cmd_up(args: argparse.Namespace) -> int:
    from shipsim.deploy.up import up

    launch = _load_launch(args.launch)
    if launch is None:
        return EXIT_USAGE
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return up(launch, stop=stop)


def cmd_status(args: argparse.Namespace) -> int:
    from shipsim.common.keys import InvalidIdError, check_id
    from shipsim.deploy import status
    from shipsim.deploy.up import connect_endpoint

    run, connect, config = args.run, args.connect, args.zenoh_config
    if args.launch:
        launch = _load_launch(args.launch)
        if launch is None:
            return EXIT_USAGE
        run = run or launch.run
        connect = connect or connect_endpoint(launch.router.listen)
        config = config or launch.observer_config
    if config and not Path(config).is_file():
        print(f"shipsim status: zenoh config file {config} does not exist", file=sys.stderr)
        return EXIT_USAGE
    try:
        if run:
            check_id(run, "run id")
    except InvalidIdError as exc:
        print(f"shipsim status: {exc}", file=sys.stderr)
        return EXIT_USAGE
    rows = status.collect(connect or "tcp/127.0.0.1:7447", run, timeout=args.timeout, config_file=config)
    if args.json:
        print(json.dumps(rows, indent=2))
    elif rows:
        print(status.table(rows))
    else:
        print(f"shipsim status: nothing answered through {connect or 'tcp/127.0.0.1:7447'}"
              + (f" for run {run!r}" if run else ""), file=sys.stderr)
    return 0 if rows else 1


# --------------------------------------------------------------------------- batch


def cmd_batch(args: argparse.Namespace) -> int:
    from shipsim.deploy.batch import run_batch
    from shipsim.services.world import generate, scenario

    if (args.random is None) == (not args.files):
        print("shipsim batch: give --random N (with --seed S) or scenario FILES", file=sys.stderr)
        return EXIT_USAGE
    if args.workers < 1 or (args.random is not None and args.random < 1) or args.seed < 0:
        print("shipsim batch: --workers and --random must be >= 1, --seed >= 0", file=sys.stderr)
        return EXIT_USAGE
    batch_id = _run_id("batch")
    out = args.out / batch_id
    jobs = []
    if args.random is not None:
        (out / "scenarios").mkdir(parents=True, exist_ok=True)
        for i in range(args.random):
            path = out / "scenarios" / f"random-{args.seed + i}.toml"
            path.write_text(generate.random_scenario(args.seed + i, kind=args.vessel or "onrt"))
            jobs.append((str(path), f"random-{args.seed + i}"))
    else:
        for i, f in enumerate(args.files):
            try:
                sc = scenario.load(f)
            except scenario.ScenarioError as exc:
                for line in exc.problems:
                    print(line, file=sys.stderr)
                return EXIT_USAGE
            jobs.append((f, f"{sc.name}-{i}"))
    print(f"batch {batch_id}: {len(jobs)} runs, {args.workers} workers, in {out}", file=sys.stderr)
    rows, agg = run_batch(jobs, out, args.workers, args.vessel, args.max_time, views=args.views,
                          progress=lambda line: print(line, file=sys.stderr, flush=True))
    print(json.dumps(agg, indent=2))
    print(f"tables: {out / 'batch.csv'}, {out / 'batch.json'}", file=sys.stderr)
    return EXIT_INFRA if any(r.get("outcome") == "error" for r in rows) else 0


# --------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="shipsim",
        description="Distributed autonomous-ship navigation simulator on Eclipse Zenoh.",
        epilog="Each service also runs alone: python -m shipsim.services.<name> --help",
    )
    p.add_argument("--version", action="version", version=f"shipsim {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    s = sub.add_parser("schema", help="write the JSON Schema of every message and of scenario files",
                       description="Write one JSON Schema file per message (for users of other languages) "
                                   "and one for the scenario file format.")
    s.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write into (created)")
    s.set_defaults(func=cmd_schema)

    s = sub.add_parser("keys", help="print the key expression table",
                       description="Print every Zenoh key expression shipsim uses.")
    s.add_argument("--run", default=None, help="run id to fill in")
    s.add_argument("--vessel", default=None, help="vessel id to fill in")
    s.add_argument("--service", default=None, help="service name to fill in")
    s.set_defaults(func=cmd_keys)

    s = sub.add_parser(
        "run", help="run a scenario: the whole stack as processes, to mission complete, contact or time limit",
        description="Run a scenario with the whole stack (router, recorder, viewer, world, dynamics, LiDAR, "
                    "autonomy, clock), each its own process; show progress; write runs/<run-id>/summary.json, "
                    "recording.mcap, <run-id>.rrd, report/, logs/ and services.json. Exit 0 completed without contact, 1 collision or timeout, 2 bad usage "
                    "or scenario, 3 a service failed.")
    s.add_argument("scenario", metavar="SCENARIO", help="scenario1, scenario2 or a scenario file")
    s.add_argument("--vessel", choices=("onrt", "otter"), default=None,
                   help="kind of every autonomous vessel (default: what the scenario says)")
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="clock mode")
    s.add_argument("--seed", type=int, default=None, help="run seed (default: the scenario's)")
    s.add_argument("--out", type=Path, default=Path("runs"), metavar="DIR", help="runs folder (default ./runs)")
    s.add_argument("--max-time", type=float, default=None, metavar="S", help="end earlier than the scenario's "
                   "time limit, simulated seconds")
    s.add_argument("--run-id", default=None, help="run id (default: generated)")
    s.add_argument("--window", type=int, default=None, metavar="STEPS",
                   help="lockstep: control steps per clock tick, 1 .. 50 (default 10); within a tick the services go "
                        "from step to step on their inputs alone, so every output is the same for any window")
    s.add_argument("--without", action="append", default=[], choices=("lidar", "autonomy"),
                   help="realtime: leave a service out, to be replaced by an outside publisher of its keys")
    s.add_argument("--router-port", type=int, default=None,
                   help="loopback port of the run's router (default: a free one), for outside clients")
    view = s.add_mutually_exclusive_group()
    view.add_argument("--view", dest="view", action="store_true",
                      help="open a Rerun viewer window (needs a display)")
    view.add_argument("--no-view", dest="view", action="store_false", help="no viewer window (the default)")
    s.add_argument("--serve", action="store_true",
                   help="serve the live view (gRPC + web viewer) on 127.0.0.1 and print its URL; after the run "
                        "it stays served until Ctrl-C")
    s.add_argument("--no-rrd", action="store_true",
                   help="do not write runs/<id>/<id>.rrd (without --view or --serve: no viewer service at all)")
    s.add_argument("--no-report", action="store_true",
                   help="do not draw runs/<id>/report/*.png at the end (`shipsim report RUN` draws them later)")
    s.set_defaults(func=cmd_run, view=False)

    s = sub.add_parser("up", help="run a stack from a launch file until Ctrl-C (hardware in the loop)",
                       description="Start the router and every local service of a launch file (TOML; see "
                                   "deploy/launch/), await the ones on other hosts, restart crashed services "
                                   "with backoff, and run until Ctrl-C. Exit 0 when stopped, 2 bad launch file, "
                                   "3 a service failed for good.")
    s.add_argument("launch", type=Path, metavar="LAUNCH", help="launch file, e.g. deploy/launch/scenario1.toml")
    s.set_defaults(func=cmd_up)

    s = sub.add_parser("status", help="list the services alive on a shipsim network",
                       description="Query every service's health through a router and print a table (run, "
                                   "service, state, pid, uptime, counters). Exit 0 if any answered, 1 if none.")
    s.add_argument("launch", type=Path, nargs="?", metavar="LAUNCH",
                   help="launch file: its router endpoint and run id are used")
    s.add_argument("--connect", default=None, metavar="ENDPOINT",
                   help="router to ask (default tcp/127.0.0.1:7447, or the launch file's)")
    s.add_argument("--run", default=None, help="only this run (default: every run)")
    s.add_argument("--zenoh-config", default=None, metavar="FILE",
                   help="join with this Zenoh json5 file (a secure network: an identity that may listen; "
                        "default: the launch file's observer_config)")
    s.add_argument("--timeout", type=float, default=2.0, metavar="S", help="how long to wait for answers")
    s.add_argument("--json", action="store_true", help="print JSON instead of a table")
    s.set_defaults(func=cmd_status)

    s = sub.add_parser("batch", help="many lockstep runs in parallel, with a table of results",
                       description="Run many scenarios (random ones, or files) in lockstep, in parallel "
                                   "processes, each in its own run namespace; write batch.csv and batch.json "
                                   "with every run and an aggregate (success rate, collisions, clearance "
                                   "percentiles, time and path length).")
    s.add_argument("files", nargs="*", metavar="FILE", help="scenario files or built-in names")
    s.add_argument("--random", type=int, default=None, metavar="N", help="N random scenarios")
    s.add_argument("--seed", type=int, default=0, help="seed of the first random scenario (default 0)")
    s.add_argument("--vessel", choices=("onrt", "otter"), default=None, help="kind of every autonomous vessel")
    s.add_argument("--workers", type=int, default=2, help="runs at a time (default %(default)s)")
    s.add_argument("--max-time", type=float, default=None, metavar="S", help="simulated time limit of each run")
    s.add_argument("--views", action="store_true",
                   help="also write each run's Rerun .rrd and report figures (slower; by default a run keeps its "
                        "summary, recording and logs: `shipsim replay` and `shipsim report` draw any of them later)")
    s.add_argument("--out", type=Path, default=Path("runs"), metavar="DIR", help="runs folder (default ./runs)")
    s.set_defaults(func=cmd_batch)

    from shipsim.services.recorder import report

    s = sub.add_parser("report", help="rebuild a run's report figures from its recording",
                       description="Write runs/<id>/report/*.png (trajectory over the LiDAR map, minimum "
                                   "distance, desired vs actual heading, actuators) from recording.mcap alone.")
    report.add_arguments(s)
    s.set_defaults(func=report.run)

    from shipsim.services.viewer import replay

    s = sub.add_parser("replay", help="draw a run again in the Rerun viewer, from its recording",
                       description="Re-open runs/<id> in the Rerun viewer from recording.mcap alone: a window "
                                   "(--view, needs a display), the web viewer on loopback (--serve), or an "
                                   ".rrd (--rrd FILE). With none: a window where a display exists, else "
                                   "RUN/replay.rrd.")
    replay.add_arguments(s)
    s.set_defaults(func=replay.main)

    from shipsim.services.dynamics import maneuver_cli
    from shipsim.services.world import scenario_cli

    s = sub.add_parser("scenario", help="list, show, validate and generate scenarios",
                       description="Scenario files: list | show NAME | validate FILE | random --seed N --out FILE.")
    scenario_cli.add_arguments(s)
    s.set_defaults(func=scenario_cli.run)

    s = sub.add_parser("maneuver", help="simulate one vessel model: schedule, turning circle, zigzag",
                       description=maneuver_cli.build_parser().description)
    maneuver_cli.add_arguments(s)
    s.set_defaults(func=maneuver_cli.run)

    s = sub.add_parser(
        "lockstep-check",
        help="run the lockstep clock with no-op participants as separate processes",
        description=("Start a Zenoh router, the lockstep clock and N participants that do no work, each "
                     "as its own process on loopback; run the given steps and print a JSON summary "
                     "(steps, wall time, ticks per second, real-time factor at --dt). Measures what the "
                     "clock protocol itself costs on this machine."),
    )
    s.add_argument("--participants", type=int, default=3, help="number of participants (default %(default)s)")
    s.add_argument("--steps", type=int, default=1000, help="steps to run (default %(default)s)")
    s.add_argument("--dt", type=float, default=0.1, help="control period, s (default %(default)s)")
    s.add_argument("--step-timeout", type=float, default=5.0, help="lockstep step timeout, s (default %(default)s)")
    s.add_argument("--run", default=None, help="run id (default: generated)")
    s.add_argument("--out", type=Path, default=None, metavar="DIR", help="runs folder (default ./runs)")
    s.set_defaults(func=cmd_lockstep_check)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
