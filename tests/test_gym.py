"""shipsim/Navigate-v0: the Gymnasium environment on the composed simulator."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import shipsim.gym as sgym  # noqa: E402  (registers the environment)
from shipsim.common import codec, keys  # noqa: E402
from shipsim.common.mcapfile import read  # noqa: E402


def test_the_environment_passes_gymnasiums_checker_on_a_scenario_and_on_a_random_world():
    from gymnasium.utils.env_checker import check_env

    for kwargs in (
        {"scenario": "scenario1", "vessel": "otter"},
        {"scenario": None, "vessel": "onrt"},
        {"scenario": "scenario1", "vessel": "onrt", "action": "actuators"},
    ):
        env = gym.make(sgym.ENV_ID, **kwargs)
        check_env(env.unwrapped, skip_render_check=True)
        env.close()


def _episode(env, seed, actions):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(obs)
        if terminated or truncated:
            break
    return out, info


def test_the_same_seed_gives_the_same_world_and_episode():
    env = gym.make(sgym.ENV_ID)  # a random world from the seed
    rng = np.random.default_rng(0)
    actions = [env.action_space.sample() for _ in range(40)]
    del rng
    a, info_a = _episode(env, 7, actions)
    b, info_b = _episode(env, 7, actions)
    c, info_c = _episode(env, 8, actions)
    env.close()
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert info_a == info_b and info_c["t"] >= 0 and not np.array_equal(a[0], c[0])


def test_the_paper_pilots_own_commands_give_the_states_of_the_composed_run(tmp_path):
    """The agent in the autonomy's seat, fed the commands the paper pilot gave in
    ``shipsim run --compose all`` of the same scenario, sees the same states, step by step."""
    from shipsim import sim

    summary = sim.run("scenario1", vessel="otter", record=tmp_path / "run.mcap", run_id="gym")
    cmds, states = [], []
    for m in read(tmp_path / "run.mcap"):
        if m.topic == keys.cmd("gym", "own"):
            cmds.append(codec.decode(m.data))
        elif m.topic == keys.state("gym", "own"):
            states.append(codec.decode(m.data))
    env = gym.make(sgym.ENV_ID, scenario="scenario1", vessel="otter", action="actuators")
    env.reset()
    agent = env.unwrapped.agent
    assert agent.last[0] == states[0]
    for cmd, want in zip(cmds, states[1:]):
        a = cmd.actuators
        env.step(np.array([a.shaft_speed_port, a.shaft_speed_starboard]))  # (float64: the very values)
        assert agent.last[0] == want, want.stamp
    assert summary["outcome"] == "completed" and agent.verdict.outcome == "completed"
    env.close()


def test_a_vector_of_environments_in_other_processes_steps_them_all():
    from gymnasium.vector import AsyncVectorEnv

    envs = AsyncVectorEnv([sgym.make_env(scenario="scenario1", vessel="otter") for _ in range(2)], context="spawn")
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, *envs.single_observation_space.shape)
        for _ in range(5):
            obs, reward, terminated, truncated, _ = envs.step(np.tile([0.1, 60.0], (2, 1)).astype(np.float32))
        assert np.isfinite(reward).all() and obs.dtype == np.float32
    finally:
        envs.close()


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="action"):
        sgym.NavigateEnv(action="joystick")
    with pytest.raises(ValueError, match="vessel"):
        sgym.NavigateEnv(vessel="kayak")
