"""Compute cost of the vessel models: microseconds per simulated second.

Run: ``python -m benchmarks.bench_dynamics [--quick]``. Each model at its default step,
RK4 and forward Euler, advanced in control periods of 0.1 s as the dynamics service does.
Baseline: the Otter written the straightforward numpy way (``otter_numpy_baseline``),
forward Euler at the same step, measured in the same process; ``ratio`` = baseline / ours.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from benchmarks.common import emit, machine, per_call_us
from benchmarks.otter_numpy_baseline import NumpyOtter
from shipsim.services.dynamics import maneuvers
from shipsim.services.dynamics.vessel import Vessel, load_params


def _vessel(kind, method):
    v = Vessel(kind, load_params(kind), method=method)
    if kind == "otter":
        v.command({"shaft_speed_port": 90.0, "shaft_speed_starboard": 60.0})
    else:
        maneuvers.approach(v)
        v.command({"rudder_angle": math.radians(20), "shaft_speed": v.parameters.values.approach_shaft_speed})
    return v


def check_agreement(seconds: float = 20.0) -> float:
    """Largest position difference between the baseline and shipsim's Otter (Euler), m."""
    ps = load_params("otter")
    base = NumpyOtter(ps.values)
    v = Vessel("otter", ps, method="euler")
    u = np.array([90.0, 60.0])
    v.command({"shaft_speed_port": 90.0, "shaft_speed_starboard": 60.0})
    eta, nu, n = np.zeros(6), np.zeros(6), np.zeros(2)
    worst = 0.0
    for _ in range(int(seconds / v.dt)):
        eta, nu, n = base.step(eta, nu, n, u, v.dt)
        v.step(v.dt)
        worst = max(worst, float(np.hypot(*(eta[:2] - v.x[:2]))))
    return worst


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 7
    print(json.dumps({"machine": machine()}), flush=True)
    agreement = check_agreement()
    if agreement > 1e-9:
        raise SystemExit(f"baseline and model disagree by {agreement} m: the comparison would be unfair")

    ps = load_params("otter")
    base = NumpyOtter(ps.values)
    dt = ps.values.dt
    state = [np.zeros(6), np.zeros(6), np.zeros(2)]
    u = np.array([90.0, 60.0])

    def baseline_second():
        for _ in range(round(1.0 / dt)):
            state[0], state[1], state[2] = base.step(state[0], state[1], state[2], u, dt)

    baseline = per_call_us(baseline_second, number=2, repeat=repeat)
    emit(
        "dynamics.otter_numpy_baseline",
        "compute_per_sim_second",
        baseline,
        "us",
        params={"integrator": "euler", "dt": dt, "agreement_m": agreement},
    )
    for kind in ("otter", "onrt", "kvlcc2"):
        for method in ("rk4", "euler"):
            v = _vessel(kind, method)

            def one_second():
                for _ in range(10):
                    v.step(0.1)

            us = per_call_us(one_second, number=20, repeat=repeat)
            emit(
                f"dynamics.{kind}",
                "compute_per_sim_second",
                us,
                "us",
                baseline=baseline if kind == "otter" else None,
                params={
                    "integrator": method,
                    "dt": v.dt,
                    "period_s": 0.1,
                    "baseline": "straightforward numpy Otter, euler" if kind == "otter" else None,
                },
            )


if __name__ == "__main__":
    main()
