"""Scale: many vessels in one world, each with its LiDAR and autonomy.

``python -m benchmarks.bench_scale [--quick]``

A generated open-water world with a buoy in every lane; N ONRT vessels side by side (lanes
25 m apart), each sailing 80 m north around its buoy. For each N:

- ``lockstep_wall_per_sim_s``: ``shipsim run`` in lockstep, wall seconds per simulated
  second (baseline: the paper's real time; ratio = real-time factor);
- ``realtime_control_hz``: the same world in realtime for 20 s: guidance messages per
  vessel per second actually produced (the target is the 10 Hz control rate: keeping up).

Full: N = 1, 10, 50 (each run cut at 30 s simulated); ``--quick``: N = 1 and 10, 15 s.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common import emit, machine


def scale_scenario(n: int, time_limit: float) -> str:
    """A TOML scenario with ``n`` vessels in parallel lanes, a buoy ahead of each."""
    lane = 25.0
    width = n * lane
    out = [
        f'name = "scale-{n}"',
        f'description = "{n} vessels in parallel lanes (benchmark)"',
        "seed = 0",
        f"time_limit = {time_limit}",
        "control_hz = 10.0",
        "",
        "[area]",
        "x_min = -20.0",
        "x_max = 120.0",
        f"y_min = {-lane:.1f}",
        f"y_max = {width:.1f}",
        "",
    ]
    for i in range(n):
        y = i * lane
        out += [
            "[[obstacles]]",
            'kind = "circle"',
            f'id = "buoy{i}"',
            f"center = [40.0, {y + 1.0:.1f}]",
            "radius = 2.0",
            "",
        ]
    for i in range(n):
        y = i * lane
        out += [
            "[[vessels]]",
            f'id = "v{i}"',
            'kind = "onrt"',
            f"start = [0.0, {y:.1f}]",
            "heading_deg = 0.0",
            "speed = 1.1",
            "",
            "[vessels.mission]",
            "waypoints = []",
            f"goal = [80.0, {y:.1f}]",
            "acceptance_radius = 3.0",
            "",
            "[vessels.lidar]",
            "range_max = 30.0",
            "",
        ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_scale", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 1 and 10, shorter runs")
    args = ap.parse_args(argv)
    sizes = (1, 10) if args.quick else (1, 10, 50)
    limit = 15.0 if args.quick else 30.0
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for n in sizes:
            f = out / f"scale-{n}.toml"
            f.write_text(scale_scenario(n, limit))
            params = {"vessels": n, "sim_limit_s": limit, **machine()}
            p = subprocess.run(
                [sys.executable, "-m", "shipsim", "run", str(f), "--no-rrd", "--out", str(out), "--run-id", f"ls-{n}"],
                capture_output=True,
                text=True,
                timeout=3600,
            )
            summary = out / f"ls-{n}" / "summary.json"
            if summary.exists():
                s = json.loads(summary.read_text())
                v = s["wall_time_s"] / max(s["sim_time_s"], 1e-9)
                emit(
                    "scale",
                    "lockstep_wall_per_sim_s",
                    v,
                    "s/s",
                    baseline=1.0,
                    params=params | {"real_time_factor": round(1 / v, 2), "outcome": s["outcome"]},
                )
            else:
                print(f"scale {n}: lockstep run failed: {p.stderr[-400:]}", file=sys.stderr)
            wall = 20.0
            p = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "shipsim",
                    "run",
                    str(f),
                    "--mode",
                    "realtime",
                    "--max-time",
                    str(wall),
                    "--no-rrd",
                    "--out",
                    str(out),
                    "--run-id",
                    f"rt-{n}",
                ],
                capture_output=True,
                text=True,
                timeout=600,
            )
            rec = out / f"rt-{n}" / "recording.mcap"
            if rec.exists():
                from shipsim.common.mcapfile import read

                stamps: dict[str, list[float]] = {}
                for m in read(rec):
                    if m.topic.endswith("/guidance"):
                        stamps.setdefault(m.topic, []).append(m.log_time / 1e9)
                rates = sorted(len(t) / (max(t) - min(t)) for t in stamps.values() if len(t) > 1 and max(t) > min(t))
                median = rates[len(rates) // 2] if rates else 0.0
                emit(
                    "scale",
                    "realtime_control_hz",
                    median,
                    "Hz",
                    params=params
                    | {
                        "target_hz": 10.0,
                        "slowest_vessel_hz": round(rates[0], 2) if rates else None,
                        "vessels_seen": len(stamps),
                    },
                )
            else:
                print(f"scale {n}: realtime run failed: {p.stderr[-400:]}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
