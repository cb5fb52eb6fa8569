"""``shipsim run SCENARIO``: the main job, one scenario with the whole stack (the work is
:func:`shipsim.deploy.supervisor.run`; the figures at the end are ``shipsim report``'s)."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from shipsim.common import vessels
from shipsim.common.exit_status import ExitStatus

from ._util import add_autonomy_arguments, autonomy_choices, bad_id, error, new_run_id, problems

HELP = "run a scenario: the whole stack as processes, to mission complete, contact or time limit"
DESCRIPTION = (
    "Run a scenario with the whole stack (router, recorder, viewer, world, dynamics, LiDAR, "
    "autonomy, clock), each its own process; show progress; write runs/<run-id>/summary.json, "
    "recording.mcap, <run-id>.rrd, report/, logs/ and services.json. Exit 0 completed without contact, "
    "1 collision, stuck or timeout, 2 bad usage or scenario, 3 a service failed."
)


def add_arguments(s: argparse.ArgumentParser) -> None:
    from shipsim.common.lockstep import DEFAULT_WINDOW, MAX_WINDOW

    s.add_argument("scenario", metavar="SCENARIO", help="scenario1, scenario2, imazu01 .. imazu22 or a scenario file")
    s.add_argument(
        "--vessel",
        choices=vessels.autonomous_names(),
        default=None,
        help="kind of every autonomous vessel (default: what the scenario says)",
    )
    s.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="clock mode")
    s.add_argument("--seed", type=int, default=None, help="run seed (default: the scenario's)")
    s.add_argument("--out", type=Path, default=Path("runs"), metavar="DIR", help="runs folder (default ./runs)")
    s.add_argument(
        "--max-time",
        type=float,
        default=None,
        metavar="S",
        help="end earlier than the scenario's time limit, simulated seconds",
    )
    s.add_argument("--run-id", default=None, help="run id (default: generated)")
    s.add_argument(
        "--window",
        type=int,
        default=None,
        metavar="STEPS",
        help=f"lockstep: control steps per clock tick, 1 .. {MAX_WINDOW} (default {DEFAULT_WINDOW}); "
        "within a tick the services go from step to step on their inputs alone, so every output "
        "is the same for any window",
    )
    s.add_argument(
        "--without",
        action="append",
        default=[],
        choices=("lidar", "autonomy"),
        help="realtime: leave a service out, to be replaced by an outside publisher of its keys",
    )
    s.add_argument(
        "--router-port",
        type=int,
        default=None,
        help="loopback port of the run's router (default: a free one), for outside clients",
    )
    view = s.add_mutually_exclusive_group()
    view.add_argument("--view", dest="view", action="store_true", help="open a Rerun viewer window (needs a display)")
    view.add_argument("--no-view", dest="view", action="store_false", help="no viewer window (the default)")
    s.add_argument(
        "--serve",
        action="store_true",
        help="serve the live view (gRPC + web viewer) on 127.0.0.1 and print its URL; after the run "
        "it stays served until Ctrl-C",
    )
    s.add_argument(
        "--no-rrd",
        action="store_true",
        help="do not write runs/<id>/<id>.rrd (without --view or --serve: no viewer service at all)",
    )
    s.add_argument(
        "--no-report",
        action="store_true",
        help="do not draw runs/<id>/report/*.png at the end (`shipsim report RUN` draws them later)",
    )
    s.add_argument(
        "--foxglove",
        action="store_true",
        help="serve the run live on a Foxglove WebSocket server on 127.0.0.1 and print the address to "
        "open in Foxglove (needs the foxglove extra); `shipsim export foxglove RUN` writes a file",
    )
    s.add_argument(
        "--foxglove-port",
        type=int,
        default=8765,
        metavar="P",
        help="port of the Foxglove server (default %(default)s; 0: a free one)",
    )
    s.add_argument(
        "--ros2",
        type=int,
        nargs="?",
        const=0,
        default=None,
        metavar="DOMAIN",
        help="every vessel a ROS 2 node over rmw_zenoh on ROS domain DOMAIN (default 0): /<vid>/scan, "
        "/<vid>/odom, /tf, /tf_static, /clock on the run's router, which ROS 2 nodes with "
        "RMW_IMPLEMENTATION=rmw_zenoh_cpp join (see docs/howto/ros2.md; needs the ros2 extra; "
        "implies a Zenoh network; vessel ids must be ROS names)",
    )
    s.add_argument(
        "--cmd-vel",
        action="store_true",
        help="with --ros2 and --mode realtime: take geometry_msgs/Twist on /<vid>/cmd_vel (linear.x speed, "
        "angular.z yaw rate) with the autonomy in set-point mode (its PID and allocation, no planner)",
    )
    s.add_argument(
        "--compose",
        action="append",
        default=[],
        metavar="GROUP",
        help="run services composed, one process per group (repeatable): 'all' (every service in one "
        "process; without a network option or --publish no router and no Zenoh at all: the "
        "fastest), 'sim' (recorder, world, dynamics, LiDAR and clock together, the autonomy in its "
        "own process), or names such as world,dynamics; the messages are the same byte for byte. "
        "Default: one process per service",
    )
    s.add_argument(
        "--publish",
        action="store_true",
        help="with --compose all: put every message on Zenoh too (a router, outside subscribers, the "
        "live view); implied by --mode realtime, --without, --router-port, --serve, --view and --ros2",
    )
    add_autonomy_arguments(s)
    s.set_defaults(view=False)


def run(args: argparse.Namespace) -> int:
    from shipsim.common.lockstep import DEFAULT_WINDOW, MAX_WINDOW
    from shipsim.deploy.batch import autonomy_argv
    from shipsim.deploy.supervisor import RunOptions
    from shipsim.deploy.supervisor import run as supervise
    from shipsim.services.world import scenario

    if (status := bad_id("run", run_id=("run id", args.run_id))) is not None:
        return status
    try:
        sc = scenario.load(args.scenario)  # a bad file is exit 2 here, before anything starts
    except scenario.ScenarioError as exc:
        return problems(exc.problems)
    if args.without and args.mode != "realtime":
        return error("run", "--without needs --mode realtime (in lockstep every participant must answer)")
    if args.seed is not None and args.seed < 0 or args.max_time is not None and not args.max_time > 0:
        return error("run", "--seed must be >= 0 and --max-time > 0")
    autonomy = autonomy_choices("run", args)
    if isinstance(autonomy, ExitStatus):
        return autonomy
    foxglove_port = None
    if args.foxglove:
        import importlib.util

        if not 0 <= args.foxglove_port <= 65535:
            return error("run", f"--foxglove-port must be 0 .. 65535, got {args.foxglove_port}")
        if importlib.util.find_spec("foxglove") is None:
            return error("run", "--foxglove needs the foxglove extra (pip install 'shipsim[foxglove]')")
        from shipsim.deploy.launcher import free_port

        foxglove_port = args.foxglove_port or free_port()
    if args.ros2 is not None:
        import importlib.util

        if not 0 <= args.ros2 <= 232:
            return error("run", f"--ros2: the ROS 2 domain id must be 0 .. 232, got {args.ros2}")
        if importlib.util.find_spec("rosbags") is None or importlib.util.find_spec("xxhash") is None:
            return error("run", "--ros2 needs the ros2 extra (pip install 'shipsim[ros2]')")
        from shipsim.services.ros2.wire import ros_name_problem

        bad = [p for v in sc.spec.vessels if (p := ros_name_problem(v.id))]
        if bad:
            return error("run", f"--ros2: vessel ids must be ROS 2 names: {'; '.join(bad)}")
    if args.cmd_vel and (args.ros2 is None or args.mode != "realtime"):
        return error("run", "--cmd-vel needs --ros2 and --mode realtime (in lockstep the ROS side only watches)")
    window = DEFAULT_WINDOW if args.window is None else args.window
    if not 1 <= window <= MAX_WINDOW:
        return error("run", f"--window must be 1 .. {MAX_WINDOW} steps")
    view = args.view
    if view:
        from shipsim.services.viewer.sinks import has_display

        if not has_display():
            error(
                "run",
                "no display here (DISPLAY/WAYLAND_DISPLAY unset): no viewer window; the .rrd is "
                "written as usual (--serve shows the live view in a browser)",
            )
            view = False
    run_id = args.run_id if args.run_id is not None else new_run_id(sc.name)
    if (status := bad_id("run", run_id=("run id", run_id))) is not None:
        return status  # a generated id from a scenario name that is not an id
    auto = [v for v in sc.spec.vessels if v.autonomous]
    waypoints = sum(len(v.mission.waypoints) + 1 for v in auto)  # every target of every autonomous vessel
    scenario_arg = args.scenario if Path(args.scenario).exists() else sc.path
    piloted = [v.id for v in auto] + [v.id for v in sc.spec.traffic if v.behaviour == "autonomy"]
    opts = RunOptions(
        scenario=str(scenario_arg),
        vessel=args.vessel,
        mode=args.mode,
        seed=args.seed,
        out=args.out,
        max_time=args.max_time,
        run_id=run_id,
        without=tuple(args.without),
        router_port=args.router_port,
        view=view,
        serve=args.serve,
        rrd=not args.no_rrd,
        window=window,
        autonomous=tuple(piloted),
        traffic=any(v.behaviour in ("keep", "route") for v in sc.spec.traffic),
        ais_reach=(sc.with_kind(args.vessel) if args.vessel else sc).ais_reach(),
        control_dt=1.0 / sc.spec.control_hz,
        time_limit=sc.spec.time_limit,
        foxglove_port=foxglove_port,
        ros2_domain=args.ros2,
        cmd_vel=args.cmd_vel,
        autonomy_args=tuple(autonomy_argv(autonomy)),
    )
    opts_autonomy = autonomy
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt))
    if args.compose:
        from shipsim.deploy.registry import COMPOSABLE, parse_groups

        try:
            groups = parse_groups(args.compose)
        except ValueError as exc:
            return error("run", str(exc))
        network = (
            args.publish
            or args.mode == "realtime"
            or args.without
            or args.router_port is not None
            or args.serve
            or view
            or args.ros2 is not None
        )
        in_process = groups == [COMPOSABLE] and not network
        opts.compose = tuple(groups)
    elif args.publish:
        return error("run", "--publish goes with --compose all")
    try:
        run_dir = args.out / run_id
        if args.compose and in_process:
            status = _composed(args, opts, run_dir, opts_autonomy)
        else:
            status = supervise(opts, waypoints)
            if sc.spec.traffic and opts.mode == "lockstep":
                _time_ratio(run_dir, opts, opts_autonomy)
        if not args.no_report and (run_dir / "recording.mcap").exists():
            try:
                from shipsim.services.recorder.report import figures

                paths = figures(run_dir)
                print(f"report: {', '.join(str(p) for p in paths)}", file=sys.stderr)
            except ImportError:
                print("report skipped: needs matplotlib (pip install 'shipsim[report]')", file=sys.stderr)
        return status
    except KeyboardInterrupt:
        error("run", "interrupted; everything stopped")
        return ExitStatus.INTERRUPTED


def _time_ratio(run_dir: Path, opts, autonomy: dict) -> None:
    """With traffic, a run of one process per service: ``time_ratio`` into its summary.json,
    the own ships' route alone run composed (the same outputs as in processes, tested), as
    :func:`shipsim.sim.run` does it."""
    import json

    from shipsim import sim

    path = run_dir / "summary.json"
    if not path.exists():
        return
    summary = json.loads(path.read_text())
    s = sim.load_scenario(opts.scenario, opts.vessel, opts.seed)
    summary.update(sim.traffic_note(s))
    sim.add_time_ratio(
        summary,
        s,
        lambda base: sim.run(base, max_time=opts.max_time, window=opts.window, run_id="alone", **autonomy),
    )
    path.write_text(json.dumps(summary, indent=2) + "\n")


def _composed(args: argparse.Namespace, opts, run_dir: Path, autonomy: dict) -> int:
    """``--compose all``: :func:`shipsim.sim.run` into the run folder, and the .rrd drawn from
    its recording unless ``--no-rrd``."""
    import json

    from shipsim import sim

    for old in ("recording.mcap", f"{opts.run_id}.rrd"):  # never read a previous run's
        (run_dir / old).unlink(missing_ok=True)
    extra = []
    if opts.foxglove_port is not None:
        from shipsim.services.foxglove.component import FoxgloveServer

        extra.append(FoxgloveServer("127.0.0.1", opts.foxglove_port))
        print(
            f"shipsim run: Foxglove live at ws://127.0.0.1:{opts.foxglove_port} (Foxglove: Open connection, "
            "Foxglove WebSocket)",
            file=sys.stderr,
            flush=True,
        )
    summary = sim.run(
        opts.scenario,
        vessel=opts.vessel,
        seed=opts.seed,
        out=run_dir,
        max_time=opts.max_time,
        window=opts.window,
        run_id=opts.run_id,
        components=extra,
        **autonomy,
    )
    print(
        f"{summary['outcome']}: {summary['sim_time_s']:.1f} s simulated in {summary['wall_time_s']:.2f} s "
        f"({summary['real_time_factor']}x, composed), min clearance {summary['min_clearance_m']} m, "
        f"{summary['contacts']} contacts; {run_dir}/summary.json",
        file=sys.stderr,
    )
    if summary.get("error"):
        error("run", summary["error"])
    if opts.rrd:
        sim.draw_views(run_dir, opts.run_id, report=False)  # the report comes after, as for every run
    print(json.dumps(summary, indent=2))
    return {"completed": ExitStatus.OK, "error": ExitStatus.INFRA}.get(summary["outcome"], ExitStatus.GOAL_NOT_MET)
