"""``shipsim batch``: many lockstep runs in parallel processes, and a table of their results.

May touch: subprocesses (each run is a ``shipsim run`` of its own, with its own run id,
router port and folder), the batch folder (``batch.csv``, ``batch.json``), stderr.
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
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

#: Longest wall time of one run before the batch gives up on it, s.
RUN_TIMEOUT = 3600.0

COLUMNS = ("run_id", "scenario", "vessel", "outcome", "exit_status", "waypoints_reached", "waypoints_total",
           "contacts", "min_clearance_m", "sim_time_s", "wall_time_s", "real_time_factor", "path_length_m",
           "mean_abs_heading_error_deg")


def _one(scenario: str, run_id: str, out: Path, vessel: str | None, max_time: float | None,
         views: bool = False) -> dict:
    argv = [sys.executable, "-m", "shipsim", "run", scenario, "--out", str(out), "--run-id", run_id]
    if not views:  # no viewer process, no figures: the recording has it all, drawn later on demand
        argv += ["--no-rrd", "--no-report"]
    if vessel:
        argv += ["--vessel", vessel]
    if max_time:
        argv += ["--max-time", str(max_time)]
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
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def aggregate(rows: list[dict]) -> dict:
    """Success rate, collisions, clearance percentiles, time and path-length statistics."""
    n = len(rows)
    clear = [r["min_clearance_m"] for r in rows if r.get("min_clearance_m") is not None]
    done = [r for r in rows if r.get("outcome") == "completed"]

    def stats(key):
        vals = [r[key] for r in done if r.get(key) is not None]
        return {"mean": statistics.fmean(vals), "median": statistics.median(vals), "min": min(vals),
                "max": max(vals)} if vals else None

    return {"runs": n, "completed": len(done), "success_rate": len(done) / n if n else None,
            "collisions": sum(r.get("outcome") == "collision" for r in rows),
            "timeouts": sum(r.get("outcome") == "timeout" for r in rows),
            "errors": sum(r.get("outcome") == "error" for r in rows),
            "min_clearance_m": {f"p{int(q * 100)}": _percentile(clear, q) for q in (0.05, 0.25, 0.5, 0.75, 0.95)},
            "sim_time_s": stats("sim_time_s"), "path_length_m": stats("path_length_m")}


def run_batch(scenarios: list[tuple[str, str]], out: Path, workers: int, vessel: str | None = None,
              max_time: float | None = None, progress=print, views: bool = False) -> tuple[list[dict], dict]:
    """Run ``(scenario, run_id)`` pairs with ``workers`` in parallel; write the tables.
    ``views``: each run also writes its ``.rrd`` and report figures."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    lock = threading.Lock()
    t0 = time.monotonic()
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_one, sc, rid, out, vessel, max_time, views) for sc, rid in scenarios]
        for fut in as_completed(futures):
            row = fut.result()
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
