"""Throughput of ``shipsim batch --dask local:2`` beside the plain local batch: runs per minute.

``python -m benchmarks.bench_dask [--quick]``

The same random worlds (seeds 0..N-1, the Otter, cut at 60 s simulated) run as a local
composed batch with ``--workers 2`` (the baseline, measured in this run) and as tasks on a
local Dask cluster of two single-threaded workers (``--dask local:2``: the cluster's start,
shipping each scenario to a worker and each recording back to the client are all in the
time). The outcomes of both must agree (``outcomes_equal``). Needs the ``cluster`` extra.
Full: 20 worlds; ``--quick``: 6.
"""

from __future__ import annotations

import argparse

from benchmarks.bench_batch import batch
from benchmarks.common import emit, machine


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_dask", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="6 worlds instead of 20")
    args = ap.parse_args(argv)
    n, vessel = (6, "otter") if args.quick else (20, "otter")
    local, rows_l = batch(n, 2, vessel)
    dask, rows_d = batch(n, 2, vessel, "--dask", "local:2")
    params = {"runs": n, "max_time_s": 60, "vessel": vessel, **machine()}
    emit(
        "batch",
        "minutes_per_run_local_2_workers",
        1 / local,
        "min",
        params=params | {"runs_per_minute": round(local, 2)},
    )
    emit(
        "batch",
        "minutes_per_run_dask_local_2",
        1 / dask,
        "min",
        baseline=1 / local,
        params=params | {"runs_per_minute": round(dask, 2), "outcomes_equal": rows_d == rows_l},
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
