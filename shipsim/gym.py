"""A Gymnasium environment on the composed simulator: ``shipsim/Navigate-v0``.

May touch: gymnasium (the ``gym`` extra), the composed components (world, dynamics, LiDAR,
clock: the same ones ``--compose all`` runs), the autonomy's heading controller and
allocation. Importing this module registers the environment::

    import gymnasium as gym
    import shipsim.gym  # noqa: F401
    env = gym.make("shipsim/Navigate-v0", scenario=None, vessel="otter")

One own vessel, in a named scenario, a scenario file, or (``scenario=None``, the default) a
random world drawn from the seed given to ``reset``. The agent takes the autonomy's place
in the lockstep protocol: each ``step`` is one control period (the scenario's, 0.1 s).

Observation (float32): the LiDAR ranges of the vessel's scan in ray order (bearing
fov/2 - k R, positive to starboard), clipped to [range_min, range_max] (+inf, no return, is
range_max; -inf, nearer than the sensor sees, is range_min); then the bearing of the active
target relative to the heading (rad, (-pi, pi], positive to starboard), its distance (m,
clipped to 10 km), and the body velocities u, v (m/s) and r (rad/s), clipped to +/-20.

Action, ``action="setpoint"`` (default): ``[heading change, shaft speed]``: the desired
heading relative to the current one (rad, within +/-pi/2) and the propeller shaft speed set
point (rad/s, 0 .. the autonomy's highest), through the vessel's own heading PID and
allocation (rudder for the ONRT, two propellers for the Otter). ``action="actuators"``: the
raw command within the model's physical limits (ONRT: rudder angle rad, shaft speed rad/s;
Otter: port and starboard shaft speeds rad/s).

Reward per step: the progress toward the active target (m its distance shrank), minus 0.01
(time), plus 100 when the mission completes, minus 100 at a contact. ``terminated`` at
mission complete or contact (the world's verdict), ``truncated`` at the time limit or when
the world calls the vessel stuck (no progress toward its target within the scenario's
stuck window: the episode is cut, not ended by the task).
``reset(seed=...)`` is deterministic: the same seed gives the same world, noise and states.
No recorder and no viewer unless ``record=FILE.mcap``.
"""

from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from shipsim.common import keys, vessels
from shipsim.common.component import Component, LockstepDriver, Stamped
from shipsim.common.geometry import wrap_angle
from shipsim.common.host import Host
from shipsim.common.messages import ActuatorCommand, LidarScan, Mission, Verdict, VesselState, actuators
from shipsim.common.mission import MissionProgress
from shipsim.deploy.composed import RunSettings, build

ENV_ID = "shipsim/Navigate-v0"
#: Reward terms: at mission complete, at a contact, per step.
GOAL_REWARD, CONTACT_REWARD, STEP_REWARD = 100.0, -100.0, -0.01
#: Largest heading change of a set-point action, rad.
MAX_TURN = math.pi / 2
_DISTANCE_CLIP, _VELOCITY_CLIP = 10_000.0, 20.0


class _Agent(Component):
    """The agent's seat in the lockstep protocol: it steps once an action for the step is in."""

    name = "autonomy"

    def __init__(self, vid: str, kind: str, mode: str) -> None:
        from shipsim.services.autonomy import params as ap
        from shipsim.services.autonomy.pid import HeadingPID

        self.vid, self.kind, self.mode = vid, kind, mode
        self.p = ap.load(kind)
        self.entry = vessels.get(kind)
        self.pid = HeadingPID(self.p.kp, self.p.ki, self.p.kd, self.p.output_limit, self.p.integral_limit)
        self.states, self.scans = Stamped(), Stamped()
        self.pending: np.ndarray | None = None
        self.verdict: Verdict | None = None
        self.last: tuple[VesselState, LidarScan] | None = None
        self._last_t: float | None = None

    def start(self, io) -> None:
        self.io = io
        mission = io.query(keys.mission(io.run, self.vid), Mission)[0]
        self.progress = MissionProgress.of(mission)
        self.cmd = io.publisher(keys.cmd(io.run, self.vid), ActuatorCommand)
        io.subscribe(keys.state(io.run, self.vid), VesselState, self._on_state)
        io.subscribe(keys.scan(io.run, self.vid), LidarScan, self._on_scan)
        io.subscribe(keys.verdict(io.run), Verdict, self._on_verdict)
        self.driver = LockstepDriver(io, self._ready, self._step)

    def _on_state(self, key, msg) -> None:
        self.states.put(self.vid, msg.stamp, msg)
        self.driver.poll()

    def _on_scan(self, key, msg) -> None:
        self.scans.put(self.vid, msg.stamp, msg)
        if self.states.has([self.vid], msg.stamp):
            self.last = (self.states.get([self.vid], msg.stamp)[self.vid], msg)
        self.driver.poll()

    def _on_verdict(self, key, msg) -> None:
        self.verdict = msg

    def _ready(self, t: float, k: int) -> bool:
        return self.pending is not None and self.states.has([self.vid], t) and self.scans.has([self.vid], t)

    def _step(self, t: float, k: int) -> None:
        state = self.states.get([self.vid], t)[self.vid]
        action, self.pending = self.pending, None
        if self.mode == "actuators":
            act = actuators(self.entry.actuator, dict(zip(self.entry.fields, (float(a) for a in action))))
        else:
            from shipsim.services.autonomy import control

            dt = 0.0 if self._last_t is None else t - self._last_t
            u = self.pid.update(float(action[0]), dt)  # the heading error is the change asked for
            shaft = float(action[1])
            cmd = (
                control.rudder_command(u, self.p, shaft)
                if self.p.actuation == "rudder"
                else control.differential_command(u, self.p, shaft)
            )
            act = actuators(self.entry.actuator, cmd)
        self._last_t = t
        self.cmd.put(ActuatorCommand(stamp=t, seq=self.cmd.next_seq(), vessel_id=self.vid, actuators=act))
        del state


class NavigateEnv(gym.Env):
    """``shipsim/Navigate-v0`` (see the module docstring).

    Parameters
    ----------
    scenario : str, Path or None
        A built-in scenario name or a scenario file; None: a random world from each reset's seed.
    vessel : str
        Kind of the own vessel: an autonomous kind of the registry (``shipsim.common.vessels``:
        otter, onrt).
    action : {"setpoint", "actuators"}
        Heading change and shaft speed through the vessel's controller, or raw actuators.
    max_time : float, optional
        Truncate earlier than the scenario's time limit, simulated s.
    record : path, optional
        Write every message of each episode into this MCAP file (overwritten at each reset).
    """

    metadata = {"render_modes": []}

    def __init__(
        self, scenario=None, vessel: str = "otter", action: str = "setpoint", max_time: float | None = None, record=None
    ) -> None:
        if action not in ("setpoint", "actuators"):
            raise ValueError(f"action must be 'setpoint' or 'actuators', got {action!r}")
        if vessel not in vessels.autonomous_names():
            raise ValueError(f"vessel must be one of {', '.join(vessels.autonomous_names())}, got {vessel!r}")
        self.scenario_arg, self.vessel, self.action_mode = scenario, vessel, action
        self.max_time, self.record = max_time, record
        self._host: Host | None = None
        template = self._scenario(0)
        info = template.fleet().vessels[0]
        self._lidar = info.lidar
        from shipsim.services.lidar.sensor import ray_count

        n = ray_count(info.lidar)
        low = np.concatenate(
            [np.full(n, info.lidar.range_min), [-math.pi, 0.0, -_VELOCITY_CLIP, -_VELOCITY_CLIP, -_VELOCITY_CLIP]]
        ).astype(np.float32)
        high = np.concatenate(
            [
                np.full(n, info.lidar.range_max),
                [math.pi, _DISTANCE_CLIP, _VELOCITY_CLIP, _VELOCITY_CLIP, _VELOCITY_CLIP],
            ]
        ).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = self._action_space()

    def _action_space(self) -> spaces.Box:
        from shipsim.services.autonomy import params as ap

        if self.action_mode == "setpoint":
            p = ap.load(self.vessel)
            return spaces.Box(
                np.array([-MAX_TURN, 0.0], np.float32),
                np.array([MAX_TURN, p.shaft_speed_max], np.float32),
                dtype=np.float32,
            )
        from shipsim.services.dynamics.vessel import command_limits, load_params

        low, high = command_limits(self.vessel, load_params(self.vessel).values)
        return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def _scenario(self, seed: int | None):
        from shipsim import sim
        from shipsim.services.world import generate
        from shipsim.services.world import scenario as sc

        if self.scenario_arg is None:
            world = sc.parse(generate.random_scenario(int(seed or 0), kind=self.vessel), f"random-{seed}")
            return world.with_kind(self.vessel)
        return sim.load_scenario(self.scenario_arg, self.vessel, seed)

    # -- the episode -----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.close()
        world_seed = int(self.np_random.integers(0, 2**31 - 1))
        s = self._scenario(world_seed if self.scenario_arg is None else seed)
        auto = [v for v in s.fleet().vessels if v.autonomous]
        if len(auto) != 1:
            raise ValueError(f"shipsim/Navigate-v0 takes one own vessel; {s.name} has {len(auto)}")
        self.vid = auto[0].vessel_id
        from pathlib import Path

        settings = RunSettings(scenario=s, max_time=self.max_time, record=Path(self.record) if self.record else None)
        self._host = host = Host("gym", strict=True)
        self.agent = _Agent(self.vid, self.vessel, self.action_mode)
        names = (["recorder"] if self.record else []) + ["world", "dynamics", "lidar", "autonomy", "clock"]
        for name in names:
            host.add(self.agent if name == "autonomy" else build(name, settings, names))
        self._pump()
        self._distance = self._target_distance()
        return self._observation(), {"scenario": s.name, "world_seed": world_seed}

    def step(self, action):
        if self._host is None:
            raise RuntimeError("call reset() before step()")
        action = np.clip(
            np.asarray(action, dtype=np.float64).reshape(-1), self.action_space.low, self.action_space.high
        )
        self.agent.pending = action
        self.agent.driver.poll()
        self._pump()
        verdict = self.agent.verdict
        before, self._distance = self._distance, self._target_distance()
        reward = (before - self._distance) + STEP_REWARD
        outcome = verdict.outcome if verdict is not None else "running"
        if outcome == "completed":
            reward += GOAL_REWARD
        elif outcome == "collision":
            reward += CONTACT_REWARD
        info = {
            "outcome": outcome,
            "t": self.agent.last[0].stamp if self.agent.last else 0.0,
            "waypoint": self.agent.progress.index,
        }
        return (
            self._observation(),
            float(reward),
            outcome in ("completed", "collision"),
            outcome in ("timeout", "stuck"),
            info,
        )

    def _pump(self) -> None:
        host = self._host
        while host._local and host.status is None:
            host._call(host._local.popleft())
        if host.failure is not None:
            raise RuntimeError(host.reason)

    def _target_distance(self) -> float:
        state = self.agent.last[0]
        target = self.agent.progress.update(state.x, state.y)
        return 0.0 if target is None else math.dist((state.x, state.y), target)

    def _observation(self) -> np.ndarray:
        state, scan = self.agent.last
        cfg = self._lidar
        ranges = np.clip(
            np.nan_to_num(np.asarray(scan.ranges, dtype=np.float64), posinf=cfg.range_max, neginf=cfg.range_min),
            cfg.range_min,
            cfg.range_max,
        )
        target = self.agent.progress.update(state.x, state.y)
        if target is None:
            bearing, distance = 0.0, 0.0
        else:
            bearing = wrap_angle(math.atan2(target[1] - state.y, target[0] - state.x) - state.psi)
            distance = min(math.dist((state.x, state.y), target), _DISTANCE_CLIP)
        tail = np.clip(
            [bearing, distance, state.u, state.v, state.r],
            self.observation_space.low[-5:],
            self.observation_space.high[-5:],
        )
        return np.concatenate([ranges, tail]).astype(np.float32)

    def close(self) -> None:
        if self._host is not None:
            self._host.close()
            self._host = None


def _make(**kwargs) -> gym.Env:
    return gym.make(ENV_ID, **kwargs)


def make_env(**kwargs):
    """A picklable factory of the environment (for ``gymnasium.vector.AsyncVectorEnv``): a
    worker that unpickles it imports this module, which registers the environment."""
    return functools.partial(_make, **kwargs)


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="shipsim.gym:NavigateEnv")
