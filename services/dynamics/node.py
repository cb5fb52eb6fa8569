"""The dynamics service: integrates vessels, publishes their state, takes their commands.

May touch: the bus (keys ``vessel/<vid>/state`` out, ``vessel/<vid>/cmd`` in, the lockstep
clock), the vessel models, the parameter files named on the command line.

Lockstep (``--mode lockstep``): on Tick k it publishes state_k of every vessel (unless it
went out already at the end of step k-1), waits for cmd_k of every vessel it is told to
await (a command whose stamp is t_k), applies it over [t_k, t_k + dt), publishes
state_{k+1} at once (so the others have it when Tick k+1 comes; not after the final tick)
and reports StepDone k. Realtime (``--mode realtime``): the vessels are
integrated against the wall clock, states go out at ``--rate``, commands apply when they
arrive, and a vessel with no command for ``--cmd-timeout`` seconds is put in failsafe
(propellers stopped, rudder amidships) until commands come again; health says so.
"""

from __future__ import annotations

import argparse
import math
import queue
import sys
import threading
import time

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.geometry import wrap_angle
from shipsim.common.lockstep import serve_mode
from shipsim.common.messages import ActuatorCommand, Fleet, RudderShaft, Tick, TwinShaft, VesselState
from shipsim.common.service import EXIT_INFRA, EXIT_USAGE, open_bus, setup_logging, stop_event
from shipsim.common.zenoh_config import add_bus_arguments

from .params import ParamsError, parse_overrides
from .vessel import KINDS, CommandError, Vessel, load_params

SERVICE = "dynamics"


class VesselSpec:
    """``ID:KIND[:x,y,psi_deg[,u]]`` from the command line."""

    def __init__(self, text: str) -> None:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise ValueError(f"--vessel {text!r}: expected ID:KIND or ID:KIND:x,y,psi_deg[,u]")
        self.vid = keys.check_id(parts[0], "vessel id")
        self.kind = parts[1]
        if self.kind not in KINDS:
            raise ValueError(f"--vessel {text!r}: kind must be one of {', '.join(KINDS)}")
        self.pose = (0.0, 0.0, 0.0, 0.0)
        if len(parts) == 3:
            try:
                nums = [float(s) for s in parts[2].split(",")]
            except ValueError:
                raise ValueError(f"--vessel {text!r}: pose must be numbers x,y,psi_deg[,u]") from None
            if len(nums) not in (3, 4) or not all(math.isfinite(n) for n in nums):
                raise ValueError(f"--vessel {text!r}: pose is x,y,psi_deg[,u] (finite numbers)")
            self.pose = (nums[0], nums[1], math.radians(nums[2]), nums[3] if len(nums) == 4 else 0.0)


def actuators_message(vessel: Vessel):
    s = vessel.state()
    if vessel.fields == ("rudder_angle", "shaft_speed"):
        return RudderShaft(rudder_angle=wrap_angle(s["rudder_angle"]), shaft_speed=s["shaft_speed"])
    return TwinShaft(shaft_speed_port=s["shaft_speed_port"], shaft_speed_starboard=s["shaft_speed_starboard"])


def state_message(vid: str, vessel: Vessel, t: float, seq: int) -> VesselState:
    """The VesselState of a vessel at simulation time ``t`` (psi wrapped to (-pi, pi])."""
    s = vessel.state()
    return VesselState(stamp=t, seq=seq, vessel_id=vid, kind=vessel.kind,
                       **{k: s[k] for k in ("x", "y", "z", "phi", "theta", "u", "v", "w", "p", "q", "r")},
                       psi=wrap_angle(s["psi"]), actuators=actuators_message(vessel))


class DynamicsNode:
    """Wires :class:`Vessel` objects to the bus (see the module docstring)."""

    def __init__(self, bus: Bus, vessels: dict[str, Vessel], *, await_cmd: set[str], cmd_timeout: float) -> None:
        self.bus = bus
        self.vessels = vessels
        self.await_cmd = await_cmd
        self.cmd_timeout = cmd_timeout
        self.t = 0.0
        self.time_offset = 0.0  # realtime: the stamp this process resumed from
        self._ahead: tuple[float, dict[str, int]] | None = None  # lockstep: (t, seqs) of the state sent early
        self.commands: queue.Queue = queue.Queue()
        self.last_cmd = {vid: -math.inf for vid in vessels}
        self.failsafe = {vid: False for vid in vessels}
        self.stale = 0
        self.pubs = {vid: bus.publisher(keys.state(bus.run, vid), VesselState) for vid in vessels}
        for vid, vessel in vessels.items():
            want = "rudder_shaft" if vessel.fields == ("rudder_angle", "shaft_speed") else "twin_shaft"

            def check(key, msg, vid=vid, want=want):
                if msg.vessel_id != vid:
                    return f"command for vessel {msg.vessel_id!r} on the key of {vid!r}"
                if msg.actuators.kind != want:
                    return f"{vid} takes {want} commands, got {msg.actuators.kind}"
                return None

            bus.subscribe(keys.cmd(bus.run, vid), ActuatorCommand, lambda k, m: self.commands.put(m), check=check)
        bus.set_details(self.details)

    def details(self) -> dict:
        d: dict = {"t": self.t, "stale_commands": self.stale}
        for vid, v in self.vessels.items():
            d[f"{vid}.failsafe"] = self.failsafe[vid]
            d[f"{vid}.saturated"] = v.saturated
        return d

    def publish(self, stamps: dict[str, float] | None = None, seqs: dict[str, int] | None = None) -> dict[str, int]:
        """Publish every vessel's state (at ``self.t``, or its own stamp); returns the seqs."""
        used = {}
        for vid, vessel in self.vessels.items():
            pub = self.pubs[vid]
            seq = seqs[vid] if seqs else pub.next_seq()
            pub.put(state_message(vid, vessel, stamps[vid] if stamps else self.t, seq))
            used[vid] = seq
        return used

    def warm_up(self) -> None:
        """Compile the model kernels now (a first compile takes seconds), not in step 0."""
        for vessel in self.vessels.values():
            probe = Vessel(vessel.kind, vessel.parameters, method=vessel.method, dt=vessel.dt)
            probe.step(probe.dt)

    def apply(self, cmd: ActuatorCommand, now: float) -> None:
        vessel = self.vessels[cmd.vessel_id]
        try:
            vessel.command(cmd.actuators.model_dump(exclude={"kind"}))
        except CommandError as exc:  # decode has checked it already: count, never crash
            self.bus.counters.error(str(exc))
            return
        self.last_cmd[cmd.vessel_id] = now
        if self.failsafe[cmd.vessel_id]:
            self.failsafe[cmd.vessel_id] = False
            self.bus.log.info("%s: commands again, failsafe released", cmd.vessel_id)
        self._update_state()

    def _update_state(self) -> None:
        self.bus.set_state("failsafe" if any(self.failsafe.values()) else "ok")

    # -- lockstep --------------------------------------------------------------------------
    def on_tick(self, tick: Tick, stop: threading.Event, resend: float = 0.5) -> None:
        """Lockstep step k: publish state_k, wait for cmd_k (stamped t_k) of every awaited
        vessel, apply the commands, integrate over the tick. state_k is published again
        while nothing arrives for ``resend`` seconds, so a lost sample cannot stall the run."""
        self.t = tick.t
        if self._ahead is not None and self._ahead[0] == tick.t:
            seqs = self._ahead[1]  # state_k went out as soon as step k-1 was integrated
        else:
            seqs = self.publish()
        pending = set(self.await_cmd)
        last = time.monotonic()
        while pending and not stop.is_set():
            try:
                cmd = self.commands.get(timeout=0.05)
            except queue.Empty:
                if time.monotonic() - last > resend:
                    self.publish(seqs=seqs)
                    last = time.monotonic()
                continue
            if not self._take(cmd, tick.t):
                continue
            if cmd.vessel_id in pending and cmd.stamp == tick.t:
                pending.discard(cmd.vessel_id)
                last = time.monotonic()
        if pending:  # stopped before the commands came: integrating without them would make a
            return   # state no deterministic run has
        while True:  # commands nobody awaited (a joystick, say) apply too
            try:
                self._take(self.commands.get_nowait(), tick.t)
            except queue.Empty:
                break
        for vessel in self.vessels.values():
            vessel.step(tick.dt)
        # state_{k+1} now, not at tick k+1: the LiDAR, the world and the autonomy have it when
        # the tick comes, one message hop fewer per step. The stamp is the clock's own
        # formula (step * dt), so it equals tick k+1's t exactly.
        if not tick.final:
            self.t = (tick.step + 1) * tick.dt
            self._ahead = (self.t, self.publish())

    def _take(self, cmd: ActuatorCommand, t: float) -> bool:
        """Apply a lockstep command unless it answers an earlier or a later step."""
        if cmd.stamp != t and cmd.vessel_id in self.await_cmd:
            self.stale += 1  # cmd_{k-1} late, or a stamp from the future: never applied
            return False
        self.apply(cmd, t)
        return True

    # -- realtime --------------------------------------------------------------------------
    def resume(self, states: dict[str, VesselState]) -> list[str]:
        """Start from the vessels' last published states (a restart in realtime): pose,
        velocities and actuators, and the clock from the newest stamp; returns who resumed."""
        resumed = []
        for vid, st in states.items():
            vessel = self.vessels.get(vid)
            if vessel is None or st.kind != vessel.kind:
                continue
            vessel.set_state(**{k: getattr(st, k) for k in ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w",
                                                            "p", "q", "r")})
            vessel.set_state(**{f: getattr(st.actuators, f) for f in vessel.fields if hasattr(st.actuators, f)})
            self.time_offset = max(self.time_offset, st.stamp)
            resumed.append(vid)
        return resumed

    def run_realtime(self, stop: threading.Event, rate: float) -> None:
        period = 1.0 / rate
        tick = min(min(v.dt for v in self.vessels.values()), period)
        t0 = time.monotonic()
        steps = {vid: 0 for vid in self.vessels}
        next_pub = t0
        while not stop.is_set():
            now = time.monotonic()
            while True:
                try:
                    self.apply(self.commands.get_nowait(), now)
                except queue.Empty:
                    break
            for vid, vessel in self.vessels.items():
                if not self.failsafe[vid] and now - max(self.last_cmd[vid], t0) > self.cmd_timeout:
                    self.failsafe[vid] = True
                    vessel.stop_actuators()
                    self.bus.log.warning("%s: no command for %.1f s: failsafe (propellers stopped, rudder "
                                         "amidships)", vid, self.cmd_timeout)
                    self._update_state()
                target = int((now - t0) / vessel.dt)
                if target > steps[vid]:
                    vessel.step((target - steps[vid]) * vessel.dt)
                    steps[vid] = target
            self.t = self.time_offset + now - t0
            self.bus.sim_time = self.t
            if now >= next_pub:
                self.publish(stamps={vid: self.time_offset + steps[vid] * v.dt for vid, v in self.vessels.items()})
                next_pub += period * max(1, math.floor((now - next_pub) / period) + 1)
            stop.wait(max(0.0, min(next_pub, time.monotonic() + tick) - time.monotonic()))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m shipsim.services.dynamics",
                                description="Vessel dynamics service: publishes vessel/<id>/state, takes vessel/<id>/cmd.")
    p.add_argument("--run", required=True, help="run id")
    p.add_argument("--name", default=SERVICE,
                   help="service name: health, liveliness and lockstep done keys (default %(default)s; give each "
                        "dynamics process of a run its own)")
    p.add_argument("--from-world", action="store_true",
                   help="take the vessels (kind, start state, parameter overrides) from the world's fleet")
    p.add_argument("--world-timeout", type=float, default=60.0,
                   help="with --from-world: longest wait for the fleet, s (default %(default)s)")
    p.add_argument("--vessel", action="append", default=[], metavar="ID:KIND[:x,y,psi_deg[,u]]",
                   help="a vessel to simulate (repeatable): id, kind (onrt, otter, kvlcc2), optional start pose "
                        "in m and degrees from north and surge speed in m/s")
    p.add_argument("--params", action="append", default=[], metavar="ID=FILE",
                   help="parameter file of one vessel (default: the built-in one of its kind)")
    p.add_argument("--set", action="append", default=[], metavar="ID:KEY=VALUE",
                   help="override one parameter of one vessel, repeatable")
    p.add_argument("--integrator", choices=("rk4", "euler"), default="rk4")
    p.add_argument("--dt", type=float, default=None, help="integration step, s (default: each model's)")
    p.add_argument("--mode", dest="clock_mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="clock mode (default %(default)s)")
    p.add_argument("--rate", type=float, default=10.0, help="realtime state rate, Hz (default %(default)s)")
    p.add_argument("--cmd-timeout", type=float, default=1.0,
                   help="realtime failsafe: no command for this long stops the vessel, s (default %(default)s)")
    p.add_argument("--no-await", action="append", default=[], metavar="ID",
                   help="lockstep: do not wait for commands of this vessel (nobody commands it; with --from-world "
                        "the fleet's vessels that are not autonomous are not waited for either)")
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def vessels_from_fleet(fleet: Fleet, args) -> dict[str, Vessel]:
    """The fleet's vessels, with their overrides and start states."""
    vessels = {}
    for info in fleet.vessels:
        ps = load_params(info.kind, None, dict(info.overrides))
        v = Vessel(info.kind, ps, method=args.integrator, dt=args.dt)
        v.set_state(x=info.x, y=info.y, psi=info.psi, u=info.u)
        vessels[info.vessel_id] = v
    return vessels


def build_vessels(args) -> dict[str, Vessel]:
    specs = [VesselSpec(text) for text in args.vessel]
    ids = [s.vid for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("vessel ids must be unique")
    files = {}
    for item in args.params:
        vid, sep, path = item.partition("=")
        if not sep or vid not in ids:
            raise ValueError(f"--params {item!r}: expected ID=FILE for one of {', '.join(ids)}")
        files[vid] = path
    overrides: dict[str, list[str]] = {vid: [] for vid in ids}
    for item in args.set:
        vid, sep, kv = item.partition(":")
        if not sep or vid not in ids:
            raise ValueError(f"--set {item!r}: expected ID:KEY=VALUE for one of {', '.join(ids)}")
        overrides[vid].append(kv)
    vessels = {}
    for s in specs:
        ps = load_params(s.kind, files.get(s.vid), parse_overrides(overrides[s.vid]))
        v = Vessel(s.kind, ps, method=args.integrator, dt=args.dt)
        x, y, psi, u = s.pose
        v.set_state(x=x, y=y, psi=psi, u=u)
        vessels[s.vid] = v
    return vessels


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.from_world == bool(args.vessel):
            raise ValueError("give either --vessel (one or more) or --from-world")
        vessels = build_vessels(args) if args.vessel else {}
        unknown = set(args.no_await) - set(vessels)
        if unknown and not args.from_world:
            raise ValueError(f"--no-await: unknown vessel {', '.join(sorted(unknown))}")
        if not (0 < args.rate < math.inf and 0 < args.cmd_timeout < math.inf):
            raise ValueError("--rate and --cmd-timeout must be finite and > 0")
        if args.dt is not None and not (0 < args.dt < math.inf):
            raise ValueError("--dt must be finite and > 0")
        keys.check_id(args.run, "run id")
        keys.check_id(args.name, "--name")
    except (ValueError, ParamsError) as exc:  # InvalidIdError is a ValueError
        print(f"dynamics: {exc}", file=sys.stderr)
        return EXIT_USAGE
    log = setup_logging(args.name, args.log_level)
    stop = stop_event()
    bus = open_bus(args.name, args.run, args)
    try:
        if args.from_world:
            fleet = bus.query_until(keys.fleet(args.run), Fleet, stop, args.world_timeout)
            if fleet is None:
                if not stop.is_set():
                    log.error("no fleet on %s within %g s: is the world service running?", keys.fleet(args.run),
                              args.world_timeout)
                return 0 if stop.is_set() else EXIT_INFRA
            try:
                vessels = vessels_from_fleet(fleet, args)
            except ParamsError as exc:
                log.error("the fleet's parameters are unusable: %s", exc)
                return EXIT_USAGE
            args.no_await += [v.vessel_id for v in fleet.vessels if not v.autonomous]  # nobody pilots them
        node = DynamicsNode(bus, vessels, await_cmd=set(vessels) - set(args.no_await), cmd_timeout=args.cmd_timeout)
        if args.clock_mode == "realtime" and args.from_world:  # a restart: the world keeps the last states
            last = {}
            for vid in vessels:
                got = bus.query(keys.state(args.run, vid), VesselState, timeout=1.0)
                if got and got[0].vessel_id == vid:
                    last[vid] = got[0]
            for vid in node.resume(last):
                log.info("%s: resuming from its last state (t = %.2f s, x = %.1f m, y = %.1f m)", vid,
                         last[vid].stamp, last[vid].x, last[vid].y)
        node.warm_up()
        log.info("%s: %s", args.clock_mode, ", ".join(f"{vid} ({v.kind}, dt {v.dt:g} s)" for vid, v in vessels.items()))
        serve_mode(bus, args.clock_mode, lambda tick: node.on_tick(tick, stop),
                   lambda: node.run_realtime(stop, args.rate), stop)
    finally:
        bus.close()
    return 0
