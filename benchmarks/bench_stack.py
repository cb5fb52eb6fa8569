"""The whole distributed stack in lockstep: real-time factor, with and without the view.

``python -m benchmarks.bench_stack [--quick]``

Each entry is one ``shipsim run`` (router, recorder, world, dynamics, LiDAR, autonomy, clock:
separate processes, default rates: 10 Hz control and LiDAR, the dynamics' own step), with
``--no-rrd`` unless it measures the view. The value is wall seconds per simulated second
from the first to the last tick (the clock's own account); the baseline is the paper's
Unity-ROS system, which runs at real time (1 s per s), so ``ratio`` is the real-time
factor. Full: scenario1 and scenario2, ONRT and Otter, three runs each (median);
``--quick``: scenario1 only, one run each.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common import emit, machine

PAPER_WALL_PER_SIM = 1.0  # the paper's testbed runs in real time


def run_once(out: Path, run_id: str, scenario: str, vessel: str, *extra: str) -> dict:
    """One ``shipsim run``; its summary (with the clock's wall time)."""
    p = subprocess.run([sys.executable, "-m", "shipsim", "run", scenario, "--vessel", vessel, "--out", str(out),
                        "--run-id", run_id, *extra], capture_output=True, text=True, timeout=1800)
    summary = out / run_id / "summary.json"
    if not summary.exists():
        raise RuntimeError(f"shipsim run {scenario} failed ({p.returncode}): {p.stderr[-500:]}")
    return json.loads(summary.read_text())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_stack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="scenario1 only, one run each")
    args = ap.parse_args(argv)
    scenarios = ["scenario1"] if args.quick else ["scenario1", "scenario2"]
    repeat = 1 if args.quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for scenario in scenarios:
            for vessel in ("onrt", "otter"):
                bare, view = [], []
                for i in range(repeat):  # alternate, so that load drifts hit both alike
                    s = run_once(out, f"{scenario}-{vessel}-bare-{i}", scenario, vessel, "--no-rrd")
                    bare.append(s["wall_time_s"] / s["sim_time_s"])
                    if scenario == "scenario1":
                        s = run_once(out, f"{scenario}-{vessel}-view-{i}", scenario, vessel)
                        view.append(s["wall_time_s"] / s["sim_time_s"])
                params = {"scenario": scenario, "vessel": vessel, "runs": repeat, "outcome": s["outcome"],
                          "sim_time_s": s["sim_time_s"], **machine()}
                b = statistics.median(bare)
                emit("stack", "lockstep_wall_per_sim_s", b, "s/s", baseline=PAPER_WALL_PER_SIM,
                     params=params | {"viewer": False, "real_time_factor": round(1 / b, 2)})
                if view:
                    v = statistics.median(view)
                    emit("stack", "lockstep_wall_per_sim_s_viewer_on", v, "s/s", baseline=b,
                         params=params | {"viewer": True, "real_time_factor": round(1 / v, 2),
                                          "slowdown_vs_viewer_off": round(v / b - 1, 3)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
