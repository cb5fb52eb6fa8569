"""The autonomy component: the pilots (planner, heading PID, waypoints) of one or more vessels.

May touch: its :class:`~shipsim.common.host.ComponentIO` (in: ``vessel/<vid>/state``,
``vessel/<vid>/scan``, ``vessel/<vid>/ais`` (the other vessels' AIS reports as this
vessel receives them: the governor's moving-ship rule uses them, and a planner with
``observe_ais(t, reports)`` gets them), ``mission/<vid>`` at start; out: ``vessel/<vid>/cmd`` and
``vessel/<vid>/guidance``; in set-point mode also in: ``vessel/<vid>/setpoint``), the pilot
and the parameter files it is given. It never reads
the world's geometry: it knows the world through its sensor.

Lockstep: step k runs once state_k and scan_k of every vessel are in, and answers cmd_k and
guidance_k. Realtime: at ``rate`` each vessel is stepped with its latest state and scan; a
stale scan holds the last desired heading at steerage speed, then stops (see
:mod:`.pilot`); with no state, no command is sent. A restarted realtime autonomy asks the
world for each vessel's last guidance and goes on from the waypoint it names.

Set-point mode (``setpoint=True``, realtime only): no planner; at ``rate`` each vessel
follows the latest SetPoint on ``vessel/<vid>/setpoint`` with its PID and allocation
(:mod:`.setpoint`), and stops when there is none fresher than the set-point timeout.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common import keys, vessels
from shipsim.common.component import Component, LockstepDriver, Stamped, StartFailure, for_vessel
from shipsim.common.messages import (
    ActuatorCommand,
    AisReport,
    Guidance,
    LidarScan,
    Mission,
    SetPoint,
    VesselState,
    actuators,
)

from . import moving as mv
from . import params as ap
from . import planners
from . import setpoint as spm
from .pilot import Decision, Pilot


def layers(pilot: Pilot, d: Decision) -> dict:
    """Guidance's version-2 fields: which layers beside the paper's algorithm are on and what
    the governor decided. None of them for the paper's own configuration (no governor, the
    paper's PID), whose Guidance stays version 1 byte for byte."""
    if not pilot.p.governor and pilot.p.controller == "paper":
        return {}
    out: dict = {"governor": pilot.p.governor, "controller": pilot.p.controller}
    if d.limit is not None:
        out.update(
            speed_limit=d.limit.speed,
            limit_reason=d.limit.reason,
            free_range=d.limit.free_range if math.isfinite(d.limit.free_range) else None,
        )
    return out


class Autonomy(Component):
    """Parameters: the vessels to pilot, the clock mode, the LiDAR rate (Hz, for staleness),
    the realtime control rate (Hz), parameter overrides, an autonomy parameter file, a
    planner name or import path (``package.module:Class``), a governor parameter file, and
    the longest wait for each mission at start, s."""

    name = "autonomy"

    def __init__(
        self,
        vessels: list[str],
        mode: str = "lockstep",
        *,
        lidar_rate: float = 10.0,
        rate: float = 10.0,
        overrides: dict | None = None,
        params_file=None,
        planner: str | None = None,
        governor_file=None,
        mission_timeout: float = 60.0,
        setpoint: bool = False,
    ) -> None:
        if setpoint and mode != "realtime":
            raise ValueError("set-point mode is realtime only (in lockstep outside set-points have no step)")
        self.setpoint = setpoint
        self.setpoints: dict[str, tuple[SetPoint, float]] = {}  # vid -> (latest, monotonic time received)
        self.sp_pilots: dict[str, spm.SetpointPilot] = {}
        self.vids = list(vessels)
        self.mode = mode
        self.lidar_rate = lidar_rate
        self.rate = rate
        self.overrides = dict(overrides or {})
        self.params_file = params_file
        self.planner = planner
        self.governor_file = governor_file
        self.mission_timeout = mission_timeout
        self.pilots: dict[str, Pilot] = {}
        self.kinds: dict[str, str] = {}  # vessel id -> kind, from its first state
        #: Each vessel's last guidance before a restart (the world's): its pilot goes on from it.
        self.resume: dict[str, Guidance] = {}
        self.ais: dict[str, dict[str, list[AisReport]]] = {}  # receiver -> source -> latest reports
        self.states = Stamped()
        self.scans = Stamped()
        self.scan_seen: dict[str, float] = {}
        self.modes: dict[str, str] = {vid: "waiting" for vid in self.vids}
        self.driver: LockstepDriver | None = None

    def start(self, io) -> None:
        self.io = io
        self.missions: dict[str, Mission] = {}
        for vid in self.vids:
            m = io.query_until(keys.mission(io.run, vid), Mission, self.mission_timeout)
            if m is None:
                raise StartFailure(
                    f"no mission for {vid} on {keys.mission(io.run, vid)} within {self.mission_timeout:g} s"
                )
            self.missions[vid] = m
        if self.mode == "realtime":  # a restart goes on where the crashed one was
            self.resume = {
                vid: g[0] for vid in self.vids if (g := io.query(keys.guidance(io.run, vid), Guidance, timeout=1.0))
            }
        self.cmd = {vid: io.publisher(keys.cmd(io.run, vid), ActuatorCommand) for vid in self.vids}
        self.guid = {vid: io.publisher(keys.guidance(io.run, vid), Guidance) for vid in self.vids}
        for vid in self.vids:
            io.subscribe(keys.state(io.run, vid), VesselState, self._on_state, check=for_vessel(vid))
            io.subscribe(keys.scan(io.run, vid), LidarScan, self._on_scan, check=for_vessel(vid))
            io.subscribe(keys.ais(io.run, vid), AisReport, self._on_ais, check=for_vessel(vid))
            if self.setpoint:
                io.subscribe(keys.setpoint(io.run, vid), SetPoint, self._on_setpoint, check=for_vessel(vid))
        io.set_details(
            lambda: (
                {f"{vid}.mode": self.modes[vid] for vid in self.vids}
                | {f"{vid}.waypoint": (self.pilots[vid].wm.index if vid in self.pilots else 0) for vid in self.vids}
            )
        )
        if self.mode == "lockstep":
            self.driver = LockstepDriver(io, self._ready, self._step)
        elif self.setpoint:
            io.every(1.0 / self.rate, self._realtime_setpoint)
        else:
            io.every(1.0 / self.rate, self._realtime)
        io.log.info(
            "piloting %s", ", ".join(f"{vid} ({len(m.waypoints)} waypoints)" for vid, m in self.missions.items())
        )

    def _on_state(self, key: str, msg: VesselState) -> None:
        if self.driver is not None and not self.driver.admit(key, msg):
            return
        self.states.put(msg.vessel_id, msg.stamp, msg)
        if self.driver is not None:
            self.driver.poll()

    def _on_scan(self, key: str, msg: LidarScan) -> None:
        if self.driver is not None and not self.driver.admit(key, msg):
            return
        self.scans.put(msg.vessel_id, msg.stamp, msg)
        self.scan_seen[msg.vessel_id] = self.io.now()
        if self.driver is not None:
            self.driver.poll()

    def _on_ais(self, key: str, msg: AisReport) -> None:
        """Keep the latest AIS reports of each other vessel as this vessel received them (the
        last few: one stamped now must not hide the one before it, see :meth:`ais_known`)."""
        kept = self.ais.setdefault(msg.vessel_id, {}).setdefault(msg.source_id, [])
        kept.append(msg)
        del kept[:-4]

    def ais_known(self, vid: str, t: float) -> list[AisReport]:
        """The latest AIS report of every other vessel that ``vid`` received stamped before
        ``t`` (s): in lockstep a report of step k is used from step k+1, so what a planner sees
        does not depend on whether the world's report of step k came before or after the
        state and scan of step k."""
        out = []
        for kept in self.ais.get(vid, {}).values():
            before = [r for r in kept if r.stamp < t - 1e-9]
            if before:
                out.append(max(before, key=lambda r: r.stamp))
        return out

    def _on_setpoint(self, key: str, msg: SetPoint) -> None:
        self.setpoints[msg.vessel_id] = (msg, self.io.now())

    def _realtime_setpoint(self) -> None:
        now = self.io.now()
        for vid in self.vids:
            state = self.states.latest(vid)
            if state is None:
                continue  # no state: no command
            if vid not in self.sp_pilots:
                over = dict(self.overrides)
                self.kinds[vid] = state.kind
                self.sp_pilots[vid] = spm.SetpointPilot(
                    ap.load(state.kind, self.params_file, over), spm.load(state.kind)
                )
            sp, seen = self.setpoints.get(vid, (None, -1e9))
            pilot = self.sp_pilots[vid]
            cmd = pilot.step(
                state.stamp, state.u, state.r, sp.speed if sp else None, sp.yaw_rate if sp else None, now - seen
            )
            fresh = sp is not None and now - seen <= pilot.sp.timeout
            self.io.sim_time = state.stamp
            d = Decision(
                cmd,
                "setpoint" if fresh else "stop",
                state.psi,
                state.psi,
                state.psi,
                0,
                0.0,
                np.zeros(0, dtype=np.uint8),
                np.zeros(0),
            )
            self.publish(vid, d, state.stamp, np.zeros(0), planner="setpoint")

    def pilot(self, vid: str, kind: str) -> Pilot:
        """The pilot of a vessel, built when its first state tells its kind."""
        if vid not in self.pilots:
            over = dict(self.overrides)
            if self.planner:
                over["planner"] = self.planner
            p = ap.load(kind, self.params_file, over)
            if "governor" not in over and not getattr(planners.resolve(p.planner), "governed", True):
                p = ap.load(kind, self.params_file, {**over, "governor": False})  # keep: holds its speed
            self.kinds[vid] = kind
            gov = ap.load_governor(kind, self.governor_file) if p.governor else None
            m = self.missions[vid]
            pilot = Pilot(p, m.waypoints, (m.goal.x, m.goal.y), m.acceptance_radius, 1.0 / self.lidar_rate, gov)
            g = self.resume.get(vid)
            if g is not None:  # its active waypoint; every one done if the mission was complete
                pilot.wm.index = pilot.wm.total if g.mode == "complete" else min(g.active_waypoint, pilot.wm.total)
                self.io.log.info(
                    "%s: resuming at waypoint %d of %d (the world's last guidance, t = %.1f s)",
                    vid,
                    pilot.wm.index,
                    pilot.wm.total,
                    g.stamp,
                )
            self.pilots[vid] = pilot
        return self.pilots[vid]

    def decide(self, state: VesselState, scan: LidarScan | None, age: float, t: float) -> Decision:
        pilot = self.pilot(state.vessel_id, state.kind)
        known = self.ais_known(state.vessel_id, t) if self.ais else []
        observe = getattr(pilot.planner, "observe_ais", None)
        if observe is not None:  # a planner that uses AIS gets the reports received so far
            observe(t, known)
        if scan is not None:
            bearings = scan.angle_first + scan.angle_increment * np.arange(len(scan.ranges))
            d = pilot.step(
                t,
                state.x,
                state.y,
                state.psi,
                np.asarray(scan.ranges, dtype=float),
                bearings,
                age,
                surge=state.u,
                moving=mv.targets_from_ais(known, t) if known else None,
                length=vessels.get(state.kind).length,
            )
        else:
            bearings = np.zeros(0)
            d = pilot.step(t, state.x, state.y, state.psi, None, None, age, surge=state.u)
        self.publish(state.vessel_id, d, t, bearings if len(d.zones) else np.zeros(0))
        return d

    def publish(self, vid: str, d: Decision, t: float, bearings: np.ndarray, planner: str | None = None) -> None:
        act = actuators(vessels.get(self.kinds[vid]).actuator, d.command)
        pub = self.cmd[vid]
        pub.put(ActuatorCommand(stamp=t, seq=pub.next_seq(), vessel_id=vid, actuators=act))
        if self.modes[vid] != d.mode:
            self.io.log.info(
                "t = %.1f s: %s %s (waypoint %d of %d)",
                t,
                vid,
                d.mode,
                d.active_waypoint,
                self.pilots[vid].wm.total if vid in self.pilots else 0,
            )
        self.modes[vid] = d.mode
        g = self.guid[vid]
        pilot = self.pilots.get(vid) or self.sp_pilots[vid]
        g.put(
            Guidance(
                stamp=t,
                seq=g.next_seq(),
                vessel_id=vid,
                planner=planner or pilot.planner.name,
                mode=d.mode,
                psi=d.psi,
                psi_goal=d.psi_goal,
                psi_d=d.psi_d,
                active_waypoint=d.active_waypoint,
                distance_to_waypoint=d.distance,
                r_avoid=pilot.p.r_avoid,
                bearings=bearings,
                zones=np.asarray(d.zones, dtype=np.uint8),  # (the message copies them)
                costs=np.asarray(d.costs, dtype=float),
                **(layers(pilot, d) if planner is None else {}),
            )
        )  # set-point mode: no planner, no layers

    def _ready(self, t: float, k: int) -> bool:
        return self.states.has(self.vids, t) and self.scans.has(self.vids, t)

    def _step(self, t: float, k: int) -> None:
        states, scans = self.states.get(self.vids, t), self.scans.get(self.vids, t)
        for vid in self.vids:
            self.decide(states[vid], scans[vid], 0.0, t)

    def _realtime(self) -> None:
        now = self.io.now()
        for vid in self.vids:
            state = self.states.latest(vid)
            if state is None:
                continue  # no state: no command
            scan = self.scans.latest(vid)
            age = now - self.scan_seen.get(vid, -1e9)
            self.io.sim_time = state.stamp
            self.decide(state, scan, age, state.stamp)
