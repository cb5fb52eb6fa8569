"""Run one scenario: start the stack as processes, watch it, stop it, write the summary.

May touch: the launcher, the bus (as an observer), the run folder. Imports no service code:
the services are started by their entry points and the run's facts (vessels, time limit,
control period) come from the world's Fleet message.

Order: a Zenoh router (a Python session in router mode), the recorder and the viewer (both
ready before anything is published), the world, then the dynamics, the LiDAR, the autonomy
and, in lockstep, the clock. At the end the viewer is stopped last, with time to draw what
it still holds. The run ends at mission complete (every
autonomous vessel), at the first contact, at the time limit, or when a process dies (in
lockstep at once, with exit 3; in realtime a crashed service is restarted by a
:class:`~.launcher.RestartPolicy` and the run fails only when its restart limit is spent).
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.exit_status import ExitStatus
from shipsim.common.lockstep import DEFAULT_WINDOW
from shipsim.common.messages import ActuatorCommand, Clearance, Contact, Fleet, Guidance, Verdict, VesselState
from shipsim.common.ports import web_viewer_url
from shipsim.common.stamps import ORIGIN_ENV, StampGuard
from shipsim.common.zenoh_config import BusConfig

from .registry import COMPOSABLE, SERVICES, SIM_GROUP
from .runstats import RunStats
from .launcher import Keeper, Launcher, ProcessSpec, RestartPolicy, free_port, python_module, start_router

EXIT_OK, EXIT_GOAL, EXIT_USAGE, EXIT_INFRA = (
    ExitStatus.OK,
    ExitStatus.GOAL_NOT_MET,
    ExitStatus.USAGE,
    ExitStatus.INFRA,
)


@dataclass
class RunOptions:
    """What ``shipsim run`` was asked for."""

    scenario: str
    vessel: str | None = None
    mode: str = "lockstep"
    seed: int | None = None
    out: Path = Path("runs")
    max_time: float | None = None
    run_id: str = ""
    progress: bool = True
    without: tuple[str, ...] = ()
    router_port: int | None = None
    view: bool = False
    """Open a native Rerun viewer window (the caller has checked that a display exists)."""
    serve: bool = False
    """Serve the live view on 127.0.0.1 and keep serving after the run until Ctrl-C."""
    rrd: bool = True
    """Write ``runs/<id>/<id>.rrd``."""
    restart: RestartPolicy = field(default_factory=RestartPolicy)
    """Realtime: how crashed services are restarted."""
    window: int = DEFAULT_WINDOW
    """Lockstep: control steps granted per tick (the outputs do not depend on it)."""
    compose: tuple[tuple[str, ...], ...] = ()
    """Groups of services that run composed, one process per group (see deploy.registry)."""
    autonomous: tuple[str, ...] = ()
    """The scenario's autonomous vessels (the autonomy pilots them)."""
    control_dt: float = 0.1
    """The scenario's control period, s."""
    time_limit: float = 600.0
    """The scenario's time limit, s."""
    foxglove_port: int | None = None
    """Serve the run live on a Foxglove WebSocket server on 127.0.0.1 at this port."""
    ros2_domain: int | None = None
    """Every vessel a ROS 2 node over rmw_zenoh on this ROS domain (the ros2 service)."""
    cmd_vel: bool = False
    """Realtime, with ``ros2_domain``: take ``/<vid>/cmd_vel``, the autonomy in set-point mode."""
    traffic: bool = False
    """The scenario has keep or route targets: the traffic service pilots them."""
    ais_reach: dict | None = None
    """Each own ship's AIS range, m (None: no AIS): the encounters' detection range."""
    autonomy_args: tuple[str, ...] = ()
    """Extra arguments of the autonomy service: ``--planner``, ``--governor``, ``--controller``."""

    @property
    def viewer(self) -> bool:
        """Whether the viewer service runs at all."""
        return self.view or self.serve or self.rrd


def summary_keys(run: str, vids) -> dict[str, type]:
    """The keys a run's statistics are made of, with their message types."""
    out: dict[str, type] = {keys.verdict(run): Verdict}
    for vid in vids:
        out.update(
            {
                keys.guidance(run, vid): Guidance,
                keys.state(run, vid): VesselState,
                keys.clearance(run, vid): Clearance,
                keys.contact(run, vid): Contact,
                keys.cmd(run, vid): ActuatorCommand,
            }
        )
    return out


class Observer:
    """Collects what the supervisor needs from the bus (in Zenoh callbacks: store only):
    the run's statistics, and the latest guidance and clearance for the progress line.

    ``live=False`` (a lockstep run with a recorder): only the verdicts are taken live (the
    run's end and the progress line); the statistics are read from the recording when the
    run is over (:meth:`from_recording`), which holds the same messages. Every message the
    supervisor does not subscribe to is one delivery fewer per step for the publishing
    processes and for this one (each costs the receiving process ~100-300 us of CPU here)."""

    def __init__(
        self,
        bus: Bus,
        vids: list[str],
        auto: list[str],
        origin: float | None = None,
        fleet=None,
        targets=(),
        ais_range: float | None = None,
        live: bool = True,
    ) -> None:
        self.lock = threading.Lock()
        guard = StampGuard(origin=origin) if origin is not None else None  # realtime: one lie never ends a run
        self.stats = RunStats(vids, auto, fleet, ais_range=ais_range, targets=targets)
        self.first_state: float | None = None  # monotonic time of the first state seen
        self.guidance: dict[str, Guidance] = {}
        self.clearance: dict[str, Clearance] = {}
        self.live = live
        self._stats_args = (vids, auto, fleet, ais_range, targets)
        self._keys = summary_keys(bus.run, vids)
        for key, typ in self._keys.items():
            if live or typ is Verdict:
                bus.subscribe(key, typ, self._store, guard=guard)

    def from_recording(self, path: Path) -> None:
        """Make the statistics of the messages recorded in ``path`` (as they were sent; one
        that is no valid message for its key is left out, as a live subscription would)."""
        from shipsim.common import codec
        from shipsim.common.bus import key_mismatch
        from shipsim.common.mcapfile import read

        vids, auto, fleet, ais_range, targets = self._stats_args
        stats = RunStats(vids, auto, fleet, ais_range=ais_range, targets=targets)
        for m in read(path):
            typ = self._keys.get(m.topic)
            if typ is None:
                continue
            try:
                msg = codec.decode(m.data, typ)
            except codec.DecodeError:
                continue
            if key_mismatch(m.topic, msg) is None:
                stats.add(msg)
        with self.lock:
            self.stats = stats

    def _store(self, key, msg) -> None:
        with self.lock:
            self.stats.add(msg)
            if isinstance(msg, VesselState) and self.first_state is None:
                self.first_state = time.monotonic()
            elif isinstance(msg, Guidance):
                self.guidance[msg.vessel_id] = msg
            elif isinstance(msg, Clearance):
                self.clearance[msg.vessel_id] = msg


def _summary(opts: RunOptions, fleet: Fleet, obs: Observer, auto: list[str], outcome: str, wall: float) -> dict:
    limit = min(fleet.time_limit, opts.max_time or math.inf)
    with obs.lock:
        stats = obs.stats.summary(outcome, limit)
    out: dict = {
        "scenario": fleet.scenario,
        "vessel": ",".join(sorted({v.kind for v in fleet.vessels if v.vessel_id in auto})),
        "mode": opts.mode,
        "seed": fleet.seed,
    }
    out.update(stats)
    sim = stats["sim_time_s"]
    out.update(
        waypoints_total=None, wall_time_s=round(wall, 3), real_time_factor=round(sim / wall, 2) if wall > 0 else None
    )
    return _ordered(out)


#: The order of the fields in summary.json.
SUMMARY_FIELDS = (
    "scenario",
    "vessel",
    "mode",
    "seed",
    "outcome",
    "waypoints_reached",
    "waypoints_total",
    "contacts",
    "min_clearance_m",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "path_length_m",
    "mean_abs_heading_error_deg",
)


def _ordered(summary: dict) -> dict:
    return {k: summary[k] for k in SUMMARY_FIELDS if k in summary} | {
        k: v for k, v in summary.items() if k not in SUMMARY_FIELDS
    }


def _start_viewer(lx: Launcher, opts: RunOptions, run_dir: Path, bus_args: list[str]) -> str | None:
    """Start the viewer service; returns the web viewer's URL when serving."""
    args = ["--run", opts.run_id, *bus_args]
    if opts.rrd:
        args += ["--rrd", str(run_dir / f"{opts.run_id}.rrd")]
    if opts.view:
        args.append("--spawn")
    url = None
    if opts.serve:
        grpc, web = free_port(), free_port()
        args += ["--serve", "--bind", "127.0.0.1", "--grpc-port", str(grpc), "--web-port", str(web)]
        url = web_viewer_url("127.0.0.1", web, grpc)
    lx.start(
        ProcessSpec("viewer", python_module("shipsim.services.viewer", *args), grace=45.0)
    )  # on any stop it may drain its queue (30 s at most) and finish the .rrd
    return url


def _stop_viewer(lx: Launcher, opts: RunOptions, url: str | None, say) -> None:
    """Stop the viewer once everything else has stopped (after Ctrl-C when serving)."""
    if opts.serve and lx.procs["viewer"].poll() is None:
        say(f"shipsim run: the view stays served at {url}; Ctrl-C to stop")
        try:
            while lx.procs["viewer"].poll() is None:
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    lx.stop(keep=("router",), grace=45.0)  # it drains its queue (30 s at most) and finishes the .rrd
    rrd = opts.out / opts.run_id / f"{opts.run_id}.rrd"
    if opts.rrd and rrd.exists():
        say(f"view: {rrd} (open it with `rerun {rrd}` or `shipsim replay {opts.out / opts.run_id}`)")


def group_name(group: tuple[str, ...]) -> str:
    """The process name of a group of services (its log is ``logs/<name>.log``)."""
    if set(group) == set(COMPOSABLE):
        return "all"
    return "sim" if set(group) == set(SIM_GROUP) else "-".join(group)


def plan(opts: RunOptions) -> dict[str, tuple[str, list[str]]]:
    """Every service of the run: name -> (module, its arguments without ``--run`` and the
    Zenoh options), in start order. The facts it needs (the autonomous vessels, the control
    period, the time limit) are the scenario's, in ``opts``."""
    run_dir = opts.out / opts.run_id
    mode = ["--mode", opts.mode]
    world = ["--scenario", opts.scenario, *mode]
    for flag, value in (("--vessel-kind", opts.vessel), ("--seed", opts.seed), ("--max-time", opts.max_time)):
        if value is not None:  # with --max-time the world ends the run as a timeout there
            world += [flag, repr(value) if isinstance(value, float) else str(value)]
    out = {
        "recorder": (SERVICES["recorder"].module, ["--out", str(run_dir / "recording.mcap")]),
        "world": (SERVICES["world"].module, world),
        "dynamics": (SERVICES["dynamics"].module, ["--from-world", *mode]),
        "lidar": (SERVICES["lidar"].module, mode),
    }
    auto = list(opts.autonomous)
    if auto:
        out["autonomy"] = (
            SERVICES["autonomy"].module,
            [
                *sum((["--vessel", v] for v in auto), []),
                *mode,
                *(["--setpoint"] if opts.cmd_vel else []),
                *opts.autonomy_args,
            ],
        )
    if opts.traffic:
        out["traffic"] = (SERVICES["traffic"].module, mode)
    if opts.foxglove_port is not None:
        out["foxglove"] = (SERVICES["foxglove"].module, ["--port", str(opts.foxglove_port)])
    if opts.ros2_domain is not None:
        out["ros2"] = (
            SERVICES["ros2"].module,
            ["--domain", str(opts.ros2_domain), *mode, *(["--cmd-vel"] if opts.cmd_vel else [])],
        )
    for name in opts.without:
        out.pop(name, None)
    if opts.mode == "lockstep":
        limit = min(opts.time_limit, opts.max_time or math.inf)
        steps = int(math.ceil(limit / opts.control_dt - 1e-9)) + 1  # ticks 0..N: the state at the limit too
        participants = [n for n in ("world", "dynamics", "lidar", "autonomy", "traffic") if n in out]
        out["clock"] = (
            SERVICES["clock"].module,
            [
                "--dt",
                repr(opts.control_dt),
                "--steps",
                str(steps),
                "--window",
                str(opts.window),
                "--start-timeout",
                "90",
                "--summary",
                str(run_dir / "clock.json"),
                *sum((["--participant", p] for p in participants), []),
            ],
        )
    return out


class _Run:
    """One supervised run once its router and bus are up: :meth:`start` the stack,
    :meth:`watch` it to its outcome, :meth:`finish` (stop it, make the summary)."""

    def __init__(self, opts: RunOptions, lx: Launcher, bus: Bus, bus_args: list[str], say, origin: float) -> None:
        self.opts, self.lx, self.bus, self.bus_args, self.say, self.origin = opts, lx, bus, bus_args, say, origin
        self.run_dir = opts.out / opts.run_id
        self.lockstep = opts.mode == "lockstep"
        self.services = plan(opts)
        self.group_of = {name: group for group in opts.compose for name in group if name in self.services}
        self.proc_of: dict[str, str] = {}  # service -> the process it runs in
        self.alive: set[str] = set()
        self.url: str | None = None
        self.fleet: Fleet | None = None
        self.auto: list[str] = []
        self.obs: Observer | None = None
        self.keeper: Keeper | None = None
        self.wall0 = time.monotonic()
        bus.watch_liveliness(
            keys.alive_any(opts.run_id),
            lambda k, up: self.alive.add(keys.service_of_alive_key(k) or "") if up else None,
        )

    # -- processes -------------------------------------------------------------------------
    def launch(self, name: str) -> None:
        """Start service ``name`` as its own process, or the process of its group (once)."""
        if name not in self.services:
            return
        opts, lx = self.opts, self.lx
        group = self.group_of.get(name)
        if group is None:
            module, args = self.services[name]
            lx.start(ProcessSpec(name, python_module(module, "--run", opts.run_id, *args, *self.bus_args)))
            self.proc_of[name] = name
            return
        pname = group_name(group)
        if pname not in lx.procs:
            members = sum(
                (["--member", json.dumps([n, *self.services[n][1]])] for n in group if n in self.services), []
            )
            lx.start(
                ProcessSpec(
                    pname, python_module("shipsim.deploy.group", "--run", opts.run_id, *self.bus_args, *members)
                )
            )
        self.proc_of.update({n: pname for n in group if n in self.services})

    def proc_for(self, name: str):
        return self.lx.procs[self.proc_of.get(name, name)]

    def _await_alive(self, name: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while name not in self.alive and time.monotonic() < deadline and self.proc_for(name).poll() is None:
            time.sleep(0.02)
        if name not in self.alive:
            self.say(
                f"shipsim run: the {name} did not start (see {self.run_dir}/logs/{self.proc_of.get(name, name)}.log)"
            )
        return name in self.alive

    # -- start -----------------------------------------------------------------------------
    def start(self, stop: threading.Event) -> int | None:
        """Start every service in order; None when the stack is up, else the exit status.

        Lockstep: nothing but the served messages (which the recorder asks for) flows before
        the first tick, so the services start together and the recorder is awaited before
        the clock. Realtime: data flows at once, so the recorder comes first (everything is
        recorded from the first message on).
        """
        opts, lockstep = self.opts, self.lockstep
        self.launch("recorder")
        if "foxglove" in self.services:
            self.launch("foxglove")
            self.say(
                f"shipsim run: Foxglove live at ws://127.0.0.1:{opts.foxglove_port} (Foxglove: Open connection, "
                "Foxglove WebSocket)"
            )
        if "ros2" in self.services:
            self.launch("ros2")
            router = self.bus_args[-1]
            self.say(
                f"shipsim run: ROS 2 (rmw_zenoh) on domain {opts.ros2_domain} at {router} "
                f"(ROS 2: RMW_IMPLEMENTATION=rmw_zenoh_cpp, connect to this router; docs/howto/ros2.md)"
            )
        if not lockstep and not self._await_alive("recorder", 30.0):
            return EXIT_INFRA
        if opts.viewer:
            self.url = _start_viewer(self.lx, opts, self.run_dir, self.bus_args)
            self.proc_of["viewer"] = "viewer"
            if not self._await_alive("viewer", 60.0):
                return EXIT_INFRA
            if self.url:
                self.say(f"shipsim run: live view at {self.url}")
        self.launch("world")
        if lockstep:  # their start-up overlaps the world's; both take what they need from it
            self.launch("dynamics")
            self.launch("lidar")
        self.fleet = self.bus.query_until(keys.fleet(opts.run_id), Fleet, stop, 60.0)
        if self.fleet is None:
            code = self.proc_for("world").poll()
            self.say(
                f"shipsim run: the world did not come up (status {code}; see {self.run_dir}/logs/"
                f"{self.proc_of['world']}.log)"
            )
            return EXIT_USAGE if code == 2 else EXIT_INFRA
        self.auto = [v.vessel_id for v in self.fleet.vessels if v.autonomous and v.traffic is None]
        # lockstep with a recorder: the statistics come from the recording at the end
        self.live_summary = not (lockstep and "recorder" in self.services)
        self.obs = Observer(
            self.bus,
            [v.vessel_id for v in self.fleet.vessels],
            self.auto,
            origin=None if lockstep else self.origin,
            fleet=self.fleet,
            targets=[v.vessel_id for v in self.fleet.vessels if v.traffic is not None],
            ais_range=self.opts.ais_reach,
            live=self.live_summary,
        )
        if not lockstep:  # after the observer: it sees the first state
            self.launch("dynamics")
            self.launch("lidar")
        self.launch("autonomy")
        self.launch("traffic")
        if lockstep:
            if not self._await_alive("recorder", 30.0):
                return EXIT_INFRA
            self.launch("clock")
        self.wall0 = time.monotonic()
        if not lockstep:  # a crashed service comes back; in lockstep a crash ends the run
            self.keeper = Keeper(
                self.lx,
                opts.restart,
                list(self.lx.procs),  # the router too: clients reconnect
                on_event=lambda text: self.say(f"shipsim run: {text}"),
            )
        return None

    # -- watch -----------------------------------------------------------------------------
    def watch(self) -> tuple[str, int]:
        """Poll until the run has an outcome; returns it and the exit status."""
        last_print = 0.0
        while True:
            time.sleep(0.05)
            if self._a_process_failed():
                return "error", EXIT_INFRA
            with self.obs.lock:
                end = self.obs.stats.end
            # The world's verdict ends the run; in lockstep once the clock has every
            # participant's last step too (it exits then), so nothing of it is lost.
            clock_done = self.lockstep and self.proc_for("clock").poll() == 0
            if end is not None and (not self.lockstep or clock_done):
                return end.outcome, EXIT_OK if end.outcome == "completed" else EXIT_GOAL
            if clock_done:  # every step done, no verdict: cut short
                return "timeout", EXIT_GOAL
            now = time.monotonic()
            if now - last_print > 1.0:
                last_print = now
                self.say(self._progress_line())

    def _a_process_failed(self) -> bool:
        """A service failed for good (realtime: past its restarts) or any process exited
        (but the lockstep clock, which exits 0 after the last tick)."""
        failed = False
        if self.keeper is not None:
            for name in sorted(self.keeper.poll()):
                self.say(f"shipsim run: {name} failed for good (see {self.run_dir}/logs/{name}.log)")
                failed = True
        for name, proc in self.lx.procs.items():
            if self.keeper is not None and name in self.keeper.names:
                continue
            code = proc.poll()
            if code is not None and not (name == self.proc_of.get("clock") and code == 0):
                self.say(f"shipsim run: {name} exited with status {code} (see {self.run_dir}/logs/{name}.log)")
                log_lines = (self.run_dir / "logs" / f"{name}.log").read_text().strip().splitlines()
                errors = [line for line in log_lines if " ERROR " in line or " CRITICAL " in line]
                if errors or log_lines:
                    self.say(f"  {(errors or log_lines)[-1]}")  # the reason, where the log gives one
                failed = True
        return failed

    def _progress_line(self) -> str:
        with self.obs.lock:
            sim = self.obs.stats.verdict.stamp if self.obs.stats.verdict is not None else 0.0
            latest = {v: self.obs.guidance[v] for v in self.auto if v in self.obs.guidance}
            clear = {v: c.min_clearance for v, c in self.obs.clearance.items()}
        parts = [f"t = {sim:7.1f} s"]
        if not self.obs.live and self.obs.stats.verdict is not None:  # (no guidance taken live)
            parts.append(f"waypoints reached {self.obs.stats.verdict.waypoints_reached}")
        for v, g in latest.items():
            parts.append(f"{v}: {g.mode:8s} wp {g.active_waypoint} clearance {clear.get(v, math.inf):6.2f} m")
        return "  ".join(parts)

    # -- finish ----------------------------------------------------------------------------
    def finish(self, outcome: str, waypoints_total: int) -> dict:
        """Stop the stack (the viewer last) and return the run's summary."""
        wall = time.monotonic() - (self.obs.first_state or self.wall0)
        self.lx.stop(keep=("viewer", "router"))  # the clock writes its own account of the ticks when it stops
        clock_file = self.run_dir / "clock.json"
        if self.lockstep and clock_file.exists():  # wall time from the first to the last tick
            wall = json.loads(clock_file.read_text()).get("wall_time_s") or wall
        recording = self.run_dir / "recording.mcap"
        if not self.obs.live and recording.exists():
            self.obs.from_recording(recording)
        summary = _summary(self.opts, self.fleet, self.obs, self.auto, outcome, wall)
        summary["waypoints_total"] = waypoints_total
        summary["run_id"] = self.opts.run_id
        if self.opts.viewer:
            _stop_viewer(self.lx, self.opts, self.url, self.say)
        return summary


def run(opts: RunOptions, waypoints_total: int) -> int:
    """Run the scenario; returns the exit status (0 completed, 1 collision/timeout, 3 infra)."""
    run_dir = opts.out / opts.run_id
    for old in ("clock.json", "recording.mcap", f"{opts.run_id}.rrd"):  # never read a previous run's
        (run_dir / old).unlink(missing_ok=True)
    say = (lambda *a: print(*a, file=sys.stderr, flush=True)) if opts.progress else (lambda *a: None)
    t_start = time.monotonic()
    origin = time.time()  # realtime: every stamp is at most the wall time since then
    with Launcher(run_dir, grace=3.0, env={ORIGIN_ENV: repr(origin)} if opts.mode == "realtime" else None) as lx:
        router = start_router(lx, opts.run_id, opts.router_port)
        if router is None:
            say("shipsim run: the router did not start (see logs/router.log)")
            return EXIT_INFRA
        with Bus("supervisor", opts.run_id, BusConfig(connect=[router])) as bus:
            stack = _Run(opts, lx, bus, ["--connect", router], say, origin)
            failed = stack.start(threading.Event())
            if failed is not None:
                return failed
            outcome, status = stack.watch()
            summary = stack.finish(outcome, waypoints_total)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    say(
        f"{outcome}: {summary['sim_time_s']:.1f} s simulated in {summary['wall_time_s']:.1f} s "
        f"({summary['real_time_factor']}x), min clearance {summary['min_clearance_m']} m, "
        f"{summary['contacts']} contacts; {run_dir}/summary.json "
        f"(total {time.monotonic() - t_start:.1f} s)"
    )
    print(json.dumps(summary, indent=2))
    return status
