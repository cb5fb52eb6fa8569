"""The dynamics component: integrates vessels, publishes their state, takes their commands.

May touch: its :class:`~shipsim.common.host.ComponentIO` (``vessel/<vid>/state`` out;
``vessel/<vid>/cmd`` and, taking the fleet from the world, ``world/fleet`` at start and
``world/verdict`` in), the vessel models. No transport, no files.

Lockstep (gated: the only component that makes new time): once a tick grants step k it
publishes state_k (unless it went out at the end of step k-1), waits for cmd_k of every
vessel it awaits (stamped t_k) and, with the fleet from the world, for the world's verdict
of step k; a ``running`` verdict lets it apply the commands over [t_k, t_k + dt) and
publish state_{k+1} at once (so the others have it when tick k+1 comes; not after the final
tick); any other verdict ends the run at step k, and nothing is stamped after it.

Realtime: the vessels are integrated against the wall clock, states go out at ``rate``,
commands apply when they arrive, and a vessel with no command for ``cmd_timeout`` seconds is
put in failsafe (propellers stopped, rudder amidships) until commands come again; health
says so. A restarted realtime dynamics resumes from the last states the world keeps.
"""

from __future__ import annotations

import math

from shipsim.common import keys
from shipsim.common.component import Component, LockstepDriver, Rate, Stamped, StartFailure
from shipsim.common.geometry import wrap_angle
from shipsim.common.messages import ActuatorCommand, Fleet, VesselState, Verdict, actuators

from .params import ParamsError
from .steady import steady_shaft
from .vessel import CommandError, Vessel, load_params


def actuators_message(vessel: Vessel, s: dict | None = None):
    """The actual actuator states of ``vessel`` (``s``: its :meth:`~.vessel.Vessel.state`
    already taken) as its kind's actuator message (a rudder angle wrapped to (-pi, pi])."""
    s = vessel.state() if s is None else s
    values = {f: s[f] for f in vessel.fields}
    if "rudder_angle" in values:
        values["rudder_angle"] = wrap_angle(values["rudder_angle"])
    return actuators(vessel.actuator, values)


def state_message(vid: str, vessel: Vessel, t: float, seq: int) -> VesselState:
    """The VesselState of a vessel at simulation time ``t`` (psi wrapped to (-pi, pi])."""
    s = vessel.state()
    return VesselState(
        stamp=t,
        seq=seq,
        vessel_id=vid,
        kind=vessel.kind,
        **{k: s[k] for k in ("x", "y", "z", "phi", "theta", "u", "v", "w", "p", "q", "r")},
        psi=wrap_angle(s["psi"]),
        actuators=actuators_message(vessel, s),
    )


def vessels_from_fleet(fleet: Fleet, integrator: str = "rk4", dt: float | None = None) -> dict[str, Vessel]:
    """The fleet's vessels, with their overrides and start states."""
    vessels = {}
    for info in fleet.vessels:
        ps = load_params(info.kind, None, dict(info.overrides))
        v = Vessel(info.kind, ps, method=integrator, dt=dt)
        v.set_state(x=info.x, y=info.y, psi=info.psi, u=info.u)
        if info.traffic is not None or info.under_way:  # a target, or under way: the shaft that keeps its speed
            cmd = steady_shaft(v, info.u)
            v.set_state(**cmd)
            v.command(cmd)
        vessels[info.vessel_id] = v
    return vessels


class Dynamics(Component):
    """Parameters
    ----------
    vessels : dict, optional
        vessel id -> :class:`Vessel`; None: the world's fleet (queried at start).
    mode : {"lockstep", "realtime"}
        Clock mode.
    no_await : iterable of str
        Lockstep: vessels whose commands are not awaited (nobody pilots them; with the
        world's fleet its non-autonomous vessels that are not targets are not awaited
        either; a target starts with the steady shaft of its speed, :mod:`.steady`).
    cmd_timeout : float
        Realtime failsafe: no command for this long stops the vessel, s.
    rate : float
        Realtime state rate, Hz.
    integrator, dt :
        For the fleet's vessels: ``rk4`` or ``euler``, and the integration step (s; None:
        each model's).
    world_timeout : float
        Longest wait for the fleet at start, s.
    """

    name = "dynamics"

    def __init__(
        self,
        vessels: dict[str, Vessel] | None = None,
        mode: str = "lockstep",
        *,
        no_await=(),
        cmd_timeout: float = 1.0,
        rate: float = 10.0,
        integrator: str = "rk4",
        dt: float | None = None,
        world_timeout: float = 60.0,
        resend: float = 0.5,
    ) -> None:
        self.vessels = vessels
        self.resend = resend
        self._last: dict[str, VesselState] = {}
        self._waiting: tuple[int, float] = (-1, 0.0)
        self.mode = mode
        self.no_await = set(no_await)
        self.cmd_timeout = cmd_timeout
        self.rate = rate
        self.integrator = integrator
        self.dt = dt
        self.world_timeout = world_timeout
        self.t = 0.0
        self.time_offset = 0.0  # realtime: the stamp this process resumed from
        self.stale = 0
        self.ended: Verdict | None = None
        self._sent_t: float | None = None  # lockstep: stamp of the state last published
        self._cmds = Stamped()
        self._verdicts: dict[float, Verdict] = {}
        self._loose: list[ActuatorCommand] = []  # lockstep: commands of vessels nobody awaits

    # -- start ---------------------------------------------------------------------------
    def start(self, io) -> None:
        self.io = io
        from_world = self.vessels is None
        if from_world:
            fleet = io.query_until(keys.fleet(io.run), Fleet, self.world_timeout)
            if fleet is None:
                raise StartFailure(
                    f"no fleet on {keys.fleet(io.run)} within {self.world_timeout:g} s: is the world service running?"
                )
            try:
                self.vessels = vessels_from_fleet(fleet, self.integrator, self.dt)
            except ParamsError as exc:
                raise StartFailure(f"the fleet's parameters are unusable: {exc}", status=2) from None
            # nobody pilots them (the traffic service pilots keep and route targets: awaited)
            self.no_await |= {v.vessel_id for v in fleet.vessels if not v.autonomous and v.traffic is None}
        self.await_cmd = set(self.vessels) - self.no_await
        self.last_cmd = {vid: -math.inf for vid in self.vessels}
        self.failsafe = {vid: False for vid in self.vessels}
        self.pubs = {vid: io.publisher(keys.state(io.run, vid), VesselState) for vid in self.vessels}
        for vid, vessel in self.vessels.items():
            want = vessel.actuator

            def check(key, msg, vid=vid, want=want):
                if msg.vessel_id != vid:
                    return f"command for vessel {msg.vessel_id!r} on the key of {vid!r}"
                if msg.actuators.kind != want:
                    return f"{vid} takes {want} commands, got {msg.actuators.kind}"
                return None

            io.subscribe(keys.cmd(io.run, vid), ActuatorCommand, self._on_cmd, check=check)
        io.set_details(self.details)
        self._warm_up()
        if self.mode == "lockstep":
            self.await_verdict = from_world  # the world referees the run
            if self.await_verdict:
                io.subscribe(keys.verdict(io.run), Verdict, self._on_verdict)
            self.driver = LockstepDriver(io, self._ready, self._step, gated=True)
            io.every(self.resend, self._resend)
        else:
            self.driver = None
            if from_world:
                self._resume()
            self._t0 = io.now()
            self._steps = {vid: 0 for vid in self.vessels}
            self._publish_rate = Rate(1.0 / self.rate, self._t0)
            io.every(min(min(v.dt for v in self.vessels.values()), 1.0 / self.rate), self._realtime)
        io.log.info(
            "%s: %s", self.mode, ", ".join(f"{vid} ({v.kind}, dt {v.dt:g} s)" for vid, v in self.vessels.items())
        )

    def _warm_up(self) -> None:
        """Compile the model kernels now (a first compile takes seconds), not in step 0."""
        for vessel in self.vessels.values():
            probe = Vessel(vessel.kind, vessel.parameters, method=vessel.method, dt=vessel.dt)
            probe.step(probe.dt)

    def _resume(self) -> None:
        """Realtime restart: start from the vessels' last states as the world keeps them
        (pose, velocities and actuators), and the clock from the newest stamp."""
        for vid, vessel in self.vessels.items():
            got = self.io.query(keys.state(self.io.run, vid), VesselState, timeout=1.0)
            st = got[0] if got else None
            if st is None or st.vessel_id != vid or st.kind != vessel.kind:
                continue
            vessel.set_state(
                **{k: getattr(st, k) for k in ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")}
            )
            vessel.set_state(**{f: getattr(st.actuators, f) for f in vessel.fields if hasattr(st.actuators, f)})
            self.time_offset = max(self.time_offset, st.stamp)
            self.io.log.info(
                "%s: resuming from its last state (t = %.2f s, x = %.1f m, y = %.1f m)", vid, st.stamp, st.x, st.y
            )

    def details(self) -> dict:
        d: dict = {"t": self.t, "stale_commands": self.stale}
        for vid, v in self.vessels.items():
            d[f"{vid}.failsafe"] = self.failsafe[vid]
            d[f"{vid}.saturated"] = v.saturated
        return d

    # -- commands --------------------------------------------------------------------------
    def publish(self, stamps: dict[str, float] | None = None) -> None:
        """Publish every vessel's state (at ``self.t``, or each at its own stamp)."""
        for vid, vessel in self.vessels.items():
            pub = self.pubs[vid]
            self._last[vid] = msg = state_message(vid, vessel, stamps[vid] if stamps else self.t, pub.next_seq())
            pub.put(msg)

    def _resend(self) -> None:
        """Lockstep: publish state_k again (the same message) when step k has waited for
        ``resend`` s, so that a sample lost before its subscribers were matched cannot stall
        the run (a subscriber takes a repeated stamp once)."""
        k, since = self._waiting
        if k == self.driver.next_step and self.ended is None and self.io.now() - since >= self.resend:
            for vid, msg in self._last.items():
                self.pubs[vid].put(msg)
            self._waiting = (k, self.io.now())

    def apply(self, cmd: ActuatorCommand, now: float) -> None:
        vessel = self.vessels[cmd.vessel_id]
        try:
            vessel.command(cmd.actuators.values())
        except CommandError as exc:  # decode has checked it already: count, never crash
            self.io.counters.error(str(exc))
            return
        self.last_cmd[cmd.vessel_id] = now
        if self.failsafe[cmd.vessel_id]:
            self.failsafe[cmd.vessel_id] = False
            self.io.log.info("%s: commands again, failsafe released", cmd.vessel_id)
        self.io.set_state("failsafe" if any(self.failsafe.values()) else "ok")

    def _on_cmd(self, key: str, cmd: ActuatorCommand) -> None:
        if self.driver is None:  # realtime: a command applies when it arrives
            self.apply(cmd, self.io.now())
            return
        if cmd.vessel_id not in self.await_cmd:
            self._loose.append(cmd)
            return
        if self.driver.dt is not None and cmd.stamp < self.driver.t(self.driver.next_step) - 1e-9:
            self.stale += 1  # a command for a step integrated already: never applied
            return
        if not self.driver.admit(key, cmd):
            return
        self._cmds.put(cmd.vessel_id, cmd.stamp, cmd)
        self.driver.poll()

    def _on_verdict(self, key: str, v: Verdict) -> None:
        if not self.driver.admit(key, v):
            return
        self._verdicts[v.stamp] = v
        self.driver.poll()

    # -- lockstep --------------------------------------------------------------------------
    def _ready(self, t: float, k: int) -> bool:
        if self.ended is not None:
            return False
        if self._sent_t != t:  # granted and not out yet (step 0): state_k first
            self.t = t
            self.publish()
            self._sent_t = t
        if self._waiting[0] != k:
            self._waiting = (k, self.io.now())
        if self.await_verdict:
            v = self._verdicts.get(t)
            if v is None:
                return False
            if v.outcome != "running":
                return True  # the run ends here: no commands needed
        return self._cmds.has(self.await_cmd, t)

    def _step(self, t: float, k: int) -> None:
        v = self._verdicts.pop(t, None)
        for old in [s for s in self._verdicts if s < t]:
            del self._verdicts[old]
        if v is not None and v.outcome != "running":
            self.ended = v
            self.io.log.info("the run ends at step %d (t = %.3f s): %s", k, t, v.outcome)
            return
        cmds = self._cmds.get(self.await_cmd, t)
        for vid in sorted(cmds):
            self.apply(cmds[vid], t)
        for cmd in self._loose:  # commands nobody awaited (a joystick, say) apply too
            self.apply(cmd, t)
        self._loose.clear()
        for vessel in self.vessels.values():
            vessel.step(self.driver.dt)
        # state_{k+1} now, not at tick k+1: the LiDAR, the world and the autonomy have it when
        # the tick comes, one message hop fewer per step. The stamp is the clock's own
        # formula ((k + 1) * dt), so it equals tick k+1's t exactly.
        if self.driver.final != k:
            self.t = self.driver.t(k + 1)
            self.publish()
            self._sent_t = self.t

    # -- realtime --------------------------------------------------------------------------
    def _realtime(self) -> None:
        now = self.io.now()
        for vid, vessel in self.vessels.items():
            if not self.failsafe[vid] and now - max(self.last_cmd[vid], self._t0) > self.cmd_timeout:
                self.failsafe[vid] = True
                vessel.stop_actuators()
                self.io.log.warning(
                    "%s: no command for %.1f s: failsafe (propellers stopped, rudder amidships)", vid, self.cmd_timeout
                )
                self.io.set_state("failsafe")
            target = int((now - self._t0) / vessel.dt)
            if target > self._steps[vid]:
                vessel.step((target - self._steps[vid]) * vessel.dt)
                self._steps[vid] = target
        self.t = self.time_offset + now - self._t0
        self.io.sim_time = self.t
        if self._publish_rate.due(now):
            self.publish(stamps={vid: self.time_offset + self._steps[vid] * v.dt for vid, v in self.vessels.items()})
