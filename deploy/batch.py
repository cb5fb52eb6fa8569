"""``shipsim batch``: many lockstep runs in parallel processes, and a table of their results.

May touch: worker processes, subprocesses, the batch folder (``batch.csv``, ``batch.json``,
a folder per run), stderr.

Composed (the default): ``workers`` long-lived worker processes, each running one scenario
after another with every component in the worker itself (:func:`shipsim.sim.run`: no
router, no Zenoh); the code and compiled kernels stay loaded and every run builds its world
afresh, so nothing carries over from run to run (tested message by message). With
``processes=True`` each run is a ``shipsim run`` of its own (a router and a process per
service), as before. Both write the same rows.

Scores (given per run by the caller, who knows the worlds: ``shortest_path_m``, the
shortest collision-free route, and ``optimal_time_s``, OT = that length / the vessel's
nominal speed): each row gets ``path_ratio`` = path_length_m / shortest_path_m and
``barn_score`` = success x OT / clip(AT, 2 OT, 8 OT) with AT the run's sim_time_s, after
the BARN benchmark's metric (Perille, Truong, Xiao, Stone, "Benchmarking Metric Ground
Navigation", IEEE SSRR 2020; its bounds of the actual time, 2 OT and 8 OT, as here); the
aggregate carries their mean.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import statistics
import subprocess
import sys
import threading
import time
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

#: Longest wall time of one run before the batch gives up on it, s.
RUN_TIMEOUT = 3600.0

COLUMNS = ("run_id", "scenario", "vessel", "outcome", "exit_status", "waypoints_reached", "waypoints_total",
           "contacts", "min_clearance_m", "sim_time_s", "wall_time_s", "real_time_factor", "path_length_m",
           "mean_abs_heading_error_deg", "shortest_path_m", "path_ratio", "barn_score", "planner", "governor",
           "controller")


def _composed_one(scenario: str, run_id: str, out: Path, vessel: str | None, max_time: float | None,
                  views: bool = False, autonomy: dict | None = None) -> dict:
    """One run in this (worker) process, every component composed; its row."""
    from shipsim import sim

    run_dir = out / run_id
    row = {"run_id": run_id, "scenario": scenario}
    try:
        summary = sim.run(scenario, vessel=vessel, max_time=max_time, run_id=run_id, out=run_dir, **(autonomy or {}))
    except Exception as exc:  # a bad scenario, a component that cannot start: this run's error
        (out / f"{run_id}.stderr.txt").write_text(f"{type(exc).__name__}: {exc}\n")
        row.update(outcome="error", exit_status=3)
        return row
    row.update({k: v for k, v in summary.items() if k in COLUMNS})
    row["exit_status"] = {"completed": 0, "error": 3}.get(summary["outcome"], 1)
    if views:
        sim.draw_views(run_dir, run_id)
    return row


def autonomy_argv(autonomy: dict) -> list[str]:
    """``shipsim run`` arguments of the autonomy choices (``planner``, ``governor``, ``controller``
    as :func:`shipsim.sim.run` takes them)."""
    argv = []
    if autonomy.get("planner"):
        argv += ["--planner", autonomy["planner"]]
    if autonomy.get("governor") is not None:
        argv += ["--governor", "on" if autonomy["governor"] else "off"]
    if autonomy.get("controller"):
        argv += ["--controller", autonomy["controller"]]
    return argv


def _one(scenario: str, run_id: str, out: Path, vessel: str | None, max_time: float | None,
         views: bool = False, autonomy: dict | None = None) -> dict:
    argv = [sys.executable, "-m", "shipsim", "run", scenario, "--out", str(out), "--run-id", run_id]
    if not views:  # no viewer process, no figures: the recording has it all, drawn later on demand
        argv += ["--no-rrd", "--no-report"]
    if vessel:
        argv += ["--vessel", vessel]
    if max_time:
        argv += ["--max-time", str(max_time)]
    argv += autonomy_argv(autonomy or {})
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    try:
        _, stderr = proc.communicate(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:  # SIGINT: shipsim run then stops its whole stack itself
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
        stderr = f"run took longer than {RUN_TIMEOUT} s\n{stderr}"
    status = proc.returncode
    summary_path = out / run_id / "summary.json"
    row = {"run_id": run_id, "scenario": scenario, "exit_status": status}
    if summary_path.exists():
        row.update({k: v for k, v in json.loads(summary_path.read_text()).items() if k in COLUMNS})
    else:
        row["outcome"] = "error"
        (out / f"{run_id}.stderr.txt").write_text(stderr if isinstance(stderr, str) else str(stderr))
    return row


def _percentile(values: list[float], q: float) -> float | None:
    """The ``q`` quantile (0..1) of ``values`` with linear interpolation (numpy's default), or None."""
    return float(np.quantile(values, q)) if values else None


def barn_score(success: bool, actual_time: float | None, optimal_time: float | None) -> float | None:
    """One run's BARN score: success x OT / clip(AT, 2 OT, 8 OT) (Perille et al. 2020), in
    [0, 0.5]; None without a finite positive OT."""
    if optimal_time is None or not (math.isfinite(optimal_time) and optimal_time > 0):
        return None
    if not success or actual_time is None:
        return 0.0
    return optimal_time / min(max(actual_time, 2 * optimal_time), 8 * optimal_time)


def score(row: dict, shortest_path_m: float | None, optimal_time_s: float | None) -> dict:
    """``row`` with its ``shortest_path_m``, ``path_ratio`` and ``barn_score``."""
    row = dict(row)
    finite = shortest_path_m is not None and math.isfinite(shortest_path_m) and shortest_path_m > 0
    row["shortest_path_m"] = round(shortest_path_m, 3) if finite else None
    length = row.get("path_length_m")
    row["path_ratio"] = round(length / shortest_path_m, 4) if finite and length is not None else None
    b = barn_score(row.get("outcome") == "completed", row.get("sim_time_s"), optimal_time_s if finite else None)
    row["barn_score"] = None if b is None else round(b, 4)
    return row


def aggregate(rows: list[dict]) -> dict:
    """Success rate, collisions, stuck runs, clearance percentiles, time and path-length
    statistics, the path ratio of completed runs, and the mean BARN score (over the runs that
    have one: every run, a failed one scoring 0)."""
    n = len(rows)
    clear = [r["min_clearance_m"] for r in rows if r.get("min_clearance_m") is not None]
    done = [r for r in rows if r.get("outcome") == "completed"]

    def stats(key):
        vals = [r[key] for r in done if r.get(key) is not None]
        return {"mean": statistics.fmean(vals), "median": statistics.median(vals), "min": min(vals),
                "max": max(vals)} if vals else None

    return {"runs": n, "completed": len(done), "success_rate": len(done) / n if n else None,
            "collisions": sum(r.get("outcome") == "collision" for r in rows),
            "stuck": sum(r.get("outcome") == "stuck" for r in rows),
            "timeouts": sum(r.get("outcome") == "timeout" for r in rows),
            "errors": sum(r.get("outcome") == "error" for r in rows),
            "min_clearance_m": {f"p{int(q * 100)}": _percentile(clear, q) for q in (0.05, 0.25, 0.5, 0.75, 0.95)},
            "sim_time_s": stats("sim_time_s"), "path_length_m": stats("path_length_m"),
            "path_ratio": stats("path_ratio"),
            "barn_score": statistics.fmean(barn) if (barn := [r["barn_score"] for r in rows
                                                               if r.get("barn_score") is not None]) else None}


def run_batch(scenarios: list[tuple[str, str]], out: Path, workers: int, vessel: str | None = None,
              max_time: float | None = None, progress=print, views: bool = False,
              processes: bool = False, scores: dict[str, tuple[float, float]] | None = None,
              autonomy: dict | None = None) -> tuple[list[dict], dict]:
    """Run ``(scenario, run_id)`` pairs with ``workers`` in parallel; write the tables.
    ``views``: each run also writes its ``.rrd`` and report figures. ``processes``: each run
    a ``shipsim run`` of its own, not composed in a worker. ``scores``: run id ->
    (shortest path, m; optimal time OT, s) of its world (see :func:`score`). ``autonomy``:
    ``planner``, ``governor``, ``controller`` as :func:`shipsim.sim.run` takes them."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    lock = threading.Lock()
    t0 = time.monotonic()
    if processes:
        pool, one = ThreadPoolExecutor(max_workers=workers), _one
    else:  # spawn: a fresh interpreter per worker (nothing inherited by fork)
        pool, one = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")), \
            _composed_one
    with pool:
        futures = [pool.submit(one, sc, rid, out, vessel, max_time, views, autonomy) for sc, rid in scenarios]
        for fut in as_completed(futures):
            row = fut.result()
            if scores is not None:
                row = score(row, *scores.get(row["run_id"], (None, None)))
            with lock:
                rows.append(row)
                done = len(rows)
            bar = "#" * int(30 * done / len(futures))
            progress(f"[{bar:<30}] {done}/{len(futures)} {row['run_id']}: {row.get('outcome')} "
                     f"({time.monotonic() - t0:.0f} s)")
    rows.sort(key=lambda r: r["run_id"])
    agg = aggregate(rows)
    with (out / "batch.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    (out / "batch.json").write_text(json.dumps({"runs": rows, "aggregate": agg}, indent=2) + "\n")
    return rows, agg
