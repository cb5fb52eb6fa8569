"""Throughput of ``shipsim batch``: lockstep runs per minute with 1 and 2 workers.

``python -m benchmarks.bench_batch [--quick]``

The same random worlds (seeds 0..N-1, ONRT, each cut at 60 s simulated) with ``--workers 1``
and ``--workers 2``; the baseline of the 2-worker entry is the 1-worker one (ratio > 1: the
second core helps). Full: 6 worlds; ``--quick``: 2.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

from benchmarks.common import emit, machine


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_batch", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 worlds instead of 6")
    args = ap.parse_args(argv)
    n = 2 if args.quick else 6
    per_minute = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.monotonic()
            subprocess.run([sys.executable, "-m", "shipsim", "batch", "--random", str(n), "--seed", "0", "--vessel",
                            "onrt", "--max-time", "60", "--workers", str(workers), "--out", tmp],
                           capture_output=True, text=True, timeout=3600)
            per_minute[workers] = n / ((time.monotonic() - t0) / 60)
    params = {"runs": n, "max_time_s": 60, "vessel": "onrt", **machine()}
    emit("batch", "minutes_per_run_1_worker", 1 / per_minute[1], "min",
         params=params | {"runs_per_minute": round(per_minute[1], 2)})
    emit("batch", "minutes_per_run_2_workers", 1 / per_minute[2], "min", baseline=1 / per_minute[1],
         params=params | {"runs_per_minute": round(per_minute[2], 2)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
