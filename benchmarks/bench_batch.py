"""Throughput of ``shipsim batch``: runs per minute, composed workers against process stacks.

``python -m benchmarks.bench_batch [--quick]``

The same random worlds (seeds 0..N-1, cut at 60 s simulated) with ``--workers 2``: composed
(the default: every service in long-lived worker processes) and ``--processes`` (a router
and a process per service for every run); the composed entry's baseline is the processes
one, measured in this run, so its ratio is the speed-up (the outcomes of both must agree:
``outcomes_equal``). Beside them, composed with one worker (ratio: what the second core
adds). Full: 20 worlds, the Otter; ``--quick``: 4.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import emit, machine


def batch(n: int, workers: int, vessel: str, *extra: str) -> tuple[float, list[tuple]]:
    """Runs per minute of one ``shipsim batch``, and its (run, outcome, sim time) rows."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        p = subprocess.run(
            [
                sys.executable,
                "-m",
                "shipsim",
                "batch",
                "--random",
                str(n),
                "--seed",
                "0",
                "--vessel",
                vessel,
                "--max-time",
                "60",
                "--workers",
                str(workers),
                "--out",
                tmp,
                *extra,
            ],
            capture_output=True,
            text=True,
            timeout=7200,
        )
        wall = time.monotonic() - t0
        if p.returncode != 0:
            raise RuntimeError(f"shipsim batch failed ({p.returncode}): {p.stderr[-500:]}")
        (folder,) = Path(tmp).glob("batch-*")
        rows = [(r["run_id"], r["outcome"], r["sim_time_s"]) for r in csv.DictReader((folder / "batch.csv").open())]
    return n / (wall / 60), rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_batch", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="4 worlds instead of 20")
    args = ap.parse_args(argv)
    n, vessel = (4, "otter") if args.quick else (20, "otter")
    processes, rows_p = batch(n, 2, vessel, "--processes")
    composed, rows_c = batch(n, 2, vessel)
    one, _ = batch(n, 1, vessel)
    params = {"runs": n, "max_time_s": 60, "vessel": vessel, **machine()}
    emit(
        "batch",
        "minutes_per_run_processes_2_workers",
        1 / processes,
        "min",
        params=params | {"runs_per_minute": round(processes, 2)},
    )
    emit(
        "batch",
        "minutes_per_run_composed_2_workers",
        1 / composed,
        "min",
        baseline=1 / processes,
        params=params | {"runs_per_minute": round(composed, 2), "outcomes_equal": rows_c == rows_p},
    )
    emit(
        "batch",
        "minutes_per_run_composed_1_worker",
        1 / one,
        "min",
        params=params | {"runs_per_minute": round(one, 2), "second_worker_speedup": round(composed / one, 2)},
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
