"""Environment steps per second of ``shipsim/Navigate-v0`` (one process, the Otter).

``python -m benchmarks.bench_gym [--quick]``

Episodes of scenario1 and of random worlds with a steady set-point action (straight on at
the cruise shaft speed) until they end; the value is wall seconds per step, the baseline
a target of 2 000 steps per second (ratio > 1: faster). Full: 5 episodes of each;
``--quick``: 1.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from benchmarks.common import emit, machine

TARGET_STEPS_PER_S = 2000.0


def episode(env, seed: int) -> tuple[int, float]:
    env.reset(seed=seed)
    action = np.array([0.0, 60.0], dtype=np.float32)
    n, t0 = 0, time.perf_counter()
    while True:
        _, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            return n, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_gym", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import gymnasium as gym

    import shipsim.gym as sgym

    runs = 1 if args.quick else 5
    for scenario in ("scenario1", None):
        env = gym.make(sgym.ENV_ID, scenario=scenario, vessel="otter")
        episode(env, 0)  # warm: kernels compiled, code loaded
        per_step = []
        steps = 0
        for seed in range(1, runs + 1):
            n, wall = episode(env, seed)
            per_step.append(wall / n)
            steps += n
        env.close()
        value = statistics.median(per_step)
        emit(
            "gym_step",
            "wall_per_step_s",
            value,
            "s",
            baseline=1 / TARGET_STEPS_PER_S,
            params={
                "scenario": scenario or "random",
                "vessel": "otter",
                "episodes": runs,
                "steps": steps,
                "steps_per_s": round(1 / value),
                **machine(),
            },
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
