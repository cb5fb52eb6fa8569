"""``shipsim batch``: many lockstep runs in parallel processes, and a table of their results.

May touch: worker processes, subprocesses, the batch folder (``batch.csv``, ``batch.json``,
``batch-settings.json``, a folder per run), stderr.

Composed (the default): ``workers`` long-lived worker processes, each running one scenario
after another with every component in the worker itself (:func:`shipsim.sim.run`: no
router, no Zenoh); the code and compiled kernels stay loaded and every run builds its world
afresh, so nothing carries over from run to run (tested message by message). With
``processes=True`` each run is a ``shipsim run`` of its own (a router and a process per
service), as before. Both write the same rows. A ``runner`` (:mod:`shipsim.deploy.dask_batch`)
runs them elsewhere instead and hands back the same rows.

``batch.csv`` grows a row as each run ends (flushed), so an interrupted batch keeps what it
did; ``resume=True`` skips the runs already in it.

Scores (given per run by the caller, who knows the worlds: ``shortest_path_m``, the
shortest collision-free route, and ``optimal_time_s``, OT = that length / the vessel's
nominal speed): each row gets ``path_ratio`` = path_length_m / shortest_path_m and
``barn_score`` = success x OT / clip(AT, 2 OT, 8 OT) with AT the run's sim_time_s, after
the BARN benchmark's metric (Perille, Truong, Xiao, Stone, "Benchmarking Metric Ground
Navigation", IEEE SSRR 2020; its bounds of the actual time, 2 OT and 8 OT, as here); the
aggregate carries their mean. Runs with more than one vessel also fill ``cpa_min_m``,
``r_min_m``, ``colreg_score`` and ``encounter_types`` (from the summary, docs/autonomy/scores.md);
the aggregate carries the mean ``colreg_score`` and the number of runs whose ``cpa_min_m``
fell below ``r_min_m``.
"""

from __future__ import annotations

import csv
import json
import math
import os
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

COLUMNS = (
    "run_id",
    "scenario",
    "vessel",
    "outcome",
    "exit_status",
    "waypoints_reached",
    "waypoints_total",
    "contacts",
    "min_clearance_m",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
    "path_length_m",
    "mean_abs_heading_error_deg",
    "shortest_path_m",
    "path_ratio",
    "barn_score",
    "cpa_min_m",
    "r_min_m",
    "colreg_score",
    "encounter_types",
    "time_ratio",
    "planner",
    "governor",
    "controller",
    "error",
)

#: Columns that hold text; every other one is a number (or empty).
TEXT_COLUMNS = (
    "run_id",
    "scenario",
    "vessel",
    "outcome",
    "encounter_types",
    "planner",
    "governor",
    "controller",
    "error",
)


class ResumeError(ValueError):
    """A folder that cannot be resumed as the batch asked for (one line)."""


def summary_row(run_id: str, scenario: str, summary: dict) -> dict:
    """A run's row from its summary (``summary["error"]``: a component that failed)."""
    row = {"run_id": run_id, "scenario": scenario}
    row.update({k: v for k, v in summary.items() if k in COLUMNS})
    row["exit_status"] = {"completed": 0, "error": 3}.get(summary["outcome"], 1)
    return row


def error_row(run_id: str, scenario: str, message: str) -> dict:
    """The row of a run that raised (or could not be run): outcome ``error`` and why."""
    return {
        "run_id": run_id,
        "scenario": scenario,
        "outcome": "error",
        "exit_status": 3,
        "error": " ".join(message.split())[:500],
    }


def _composed_one(
    scenario: str,
    run_id: str,
    out: Path,
    vessel: str | None,
    max_time: float | None,
    views: bool = False,
    autonomy: dict | None = None,
) -> dict:
    """One run in this (worker) process, every component composed; its row."""
    from shipsim import sim

    run_dir = out / run_id
    try:
        summary = sim.run(scenario, vessel=vessel, max_time=max_time, run_id=run_id, out=run_dir, **(autonomy or {}))
    except Exception as exc:  # a bad scenario, a component that cannot start: this run's error
        (out / f"{run_id}.stderr.txt").write_text(f"{type(exc).__name__}: {exc}\n")
        return error_row(run_id, scenario, f"{type(exc).__name__}: {exc}")
    row = summary_row(run_id, scenario, summary)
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


def _one(
    scenario: str,
    run_id: str,
    out: Path,
    vessel: str | None,
    max_time: float | None,
    views: bool = False,
    autonomy: dict | None = None,
) -> dict:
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
        text = stderr if isinstance(stderr, str) else str(stderr)
        (out / f"{run_id}.stderr.txt").write_text(text)
        row.update(outcome="error", error=(text.strip().splitlines() or [f"exit status {status}"])[-1][:500])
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
        return (
            {"mean": statistics.fmean(vals), "median": statistics.median(vals), "min": min(vals), "max": max(vals)}
            if vals
            else None
        )

    return {
        "runs": n,
        "completed": len(done),
        "success_rate": len(done) / n if n else None,
        "collisions": sum(r.get("outcome") == "collision" for r in rows),
        "stuck": sum(r.get("outcome") == "stuck" for r in rows),
        "timeouts": sum(r.get("outcome") == "timeout" for r in rows),
        "errors": sum(r.get("outcome") == "error" for r in rows),
        "min_clearance_m": {f"p{int(q * 100)}": _percentile(clear, q) for q in (0.05, 0.25, 0.5, 0.75, 0.95)},
        "sim_time_s": stats("sim_time_s"),
        "path_length_m": stats("path_length_m"),
        "path_ratio": stats("path_ratio"),
        "barn_score": statistics.fmean(barn)
        if (barn := [r["barn_score"] for r in rows if r.get("barn_score") is not None])
        else None,
        "colreg_score": statistics.fmean(cs)
        if (cs := [r["colreg_score"] for r in rows if r.get("colreg_score") is not None])
        else None,
        "cpa_below_r_min": sum(
            r["cpa_min_m"] < r["r_min_m"] for r in rows if r.get("cpa_min_m") is not None and r.get("r_min_m")
        ),
    }


def _typed(column: str, text: str | None):
    """A batch.csv cell as the row had it: text, an int, a float or None (empty)."""
    if text is None or text == "":
        return None
    if column in TEXT_COLUMNS:
        return text
    try:
        return int(text)
    except ValueError:
        return float(text)


def read_rows(out: Path) -> list[dict]:
    """The complete rows of ``out/batch.csv`` (a line cut short by an interruption is left
    out), typed as they were written; the last row of a run id wins."""
    path = out / "batch.csv"
    if not path.exists():
        return []
    rows: dict[str, dict] = {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        present = [c for c in COLUMNS if c in (reader.fieldnames or ())]  # a batch.csv of fewer columns resumes
        for raw in reader:
            if None in raw or any(raw.get(c) is None for c in present) or not raw.get("run_id") or not raw["outcome"]:
                continue  # a short (cut) line
            try:
                rows[raw["run_id"]] = {c: v for c in present if (v := _typed(c, raw[c])) is not None}
            except ValueError:
                continue
    return list(rows.values())


def check_settings(out: Path, runs: list[str], vessel: str | None, max_time: float | None, resume: bool) -> None:
    """Write ``batch-settings.json`` (the runs and what decides their outcomes) or, resuming,
    check that the folder was the same batch (:class:`ResumeError` if not)."""
    settings = {"runs": runs, "vessel": vessel, "max_time": max_time}
    path = out / "batch-settings.json"
    if resume:
        if not path.exists():
            raise ResumeError(f"{out}: not a batch folder (no batch-settings.json)")
        try:
            before = json.loads(path.read_text())
        except ValueError as exc:
            raise ResumeError(f"{path}: not readable ({exc})") from None
        for key in settings:
            if before.get(key) != settings[key]:
                raise ResumeError(
                    f"{out} was a batch of other {key.replace('_', ' ')} ({before.get(key)!r:.80}); "
                    "repeat its command line with --resume"
                )
        return
    path.write_text(json.dumps(settings, indent=1) + "\n")


def _write_csv(path: Path, rows: list[dict]) -> None:
    """``rows`` into ``path`` with a header, by an atomic rename of a file written beside it."""
    tmp = path.with_suffix(".csv.part")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class _Table:
    """batch.csv as it grows: a header, the rows already done, then each row as it comes."""

    def __init__(self, out: Path, done: list[dict]) -> None:
        _write_csv(out / "batch.csv", done)  # whole or not at all: the rows done are never at risk
        self.file = (out / "batch.csv").open("a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=COLUMNS, extrasaction="ignore")

    def add(self, row: dict) -> None:
        self.writer.writerow(row)
        self.file.flush()
        os.fsync(self.file.fileno())

    def close(self) -> None:
        self.file.close()


def _local_runner(workers: int, processes: bool):
    """Run ``todo`` in ``workers`` local processes (composed, or a ``shipsim run`` each)."""

    def runner(todo, out, vessel, max_time, views, on_row, autonomy=None):
        if processes:
            pool, one = ThreadPoolExecutor(max_workers=workers), _one
        else:  # spawn: a fresh interpreter per worker (nothing inherited by fork)
            pool, one = (
                ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")),
                _composed_one,
            )
        with pool:
            futures = [pool.submit(one, sc, rid, out, vessel, max_time, views, autonomy) for sc, rid in todo]
            for fut in as_completed(futures):
                on_row(fut.result())

    return runner


def run_batch(
    scenarios: list[tuple[str, str]],
    out: Path,
    workers: int,
    vessel: str | None = None,
    max_time: float | None = None,
    progress=print,
    views: bool = False,
    processes: bool = False,
    resume: bool = False,
    runner=None,
    scores: dict[str, tuple[float, float]] | None = None,
    autonomy: dict | None = None,
) -> tuple[list[dict], dict]:
    """Run ``(scenario, run_id)`` pairs with ``workers`` in parallel; write the tables.

    Parameters
    ----------
    scenarios : list of (str, str)
        Scenario (file or built-in name) and run id of every run.
    out : Path
        The batch folder.
    workers : int
        Runs at a time (local runners).
    vessel, max_time
        Kind of every autonomous vessel, simulated time limit of each run (s).
    progress : callable
        Called with one progress line per finished run.
    views : bool
        Each run also writes its ``.rrd`` and report figures.
    processes : bool
        Each run a ``shipsim run`` of its own, not composed in a worker.
    resume : bool
        ``out`` holds this batch already: skip the runs in its ``batch.csv``.
    runner : callable, optional
        ``runner(todo, out, vessel, max_time, views, on_row, autonomy=...)`` runs ``todo``
        elsewhere (a Dask cluster) and calls ``on_row(row)`` once per run; default: local
        worker processes.
    scores : dict, optional
        Run id -> (shortest path, m; optimal time OT, s) of its world: each new row gets
        ``shortest_path_m``, ``path_ratio`` and ``barn_score`` (see :func:`score`).
    autonomy : dict, optional
        ``planner``, ``governor``, ``controller`` of every run, as :func:`shipsim.sim.run`
        takes them (default: the parameter files').

    Raises
    ------
    ResumeError
        ``resume`` and ``out`` is not this batch's folder.
    """
    out.mkdir(parents=True, exist_ok=True)
    check_settings(out, [rid for _, rid in scenarios], vessel, max_time, resume)
    ids = {rid for _, rid in scenarios}
    rows: list[dict] = [r for r in read_rows(out) if r["run_id"] in ids] if resume else []
    skip = {r["run_id"] for r in rows}
    todo = [(sc, rid) for sc, rid in scenarios if rid not in skip]
    total = len(rows) + len(todo)
    lock = threading.Lock()
    t0 = time.monotonic()
    table = _Table(out, rows)
    if skip:
        progress(f"resuming: {len(skip)} of {total} runs already in {out / 'batch.csv'}")

    def on_row(row: dict) -> None:
        if scores is not None:
            row = score(row, *scores.get(row["run_id"], (None, None)))
        with lock:
            rows.append(row)
            table.add(row)
            done = len(rows)
        bar = "#" * int(30 * done / total)
        progress(f"[{bar:<30}] {done}/{total} {row['run_id']}: {row.get('outcome')} ({time.monotonic() - t0:.0f} s)")

    try:
        if todo:
            (runner or _local_runner(workers, processes))(todo, out, vessel, max_time, views, on_row, autonomy=autonomy)
    finally:
        table.close()
    rows.sort(key=lambda r: r["run_id"])
    agg = aggregate(rows)
    _write_csv(out / "batch.csv", rows)
    (out / "batch.json").write_text(json.dumps({"runs": rows, "aggregate": agg}, indent=2) + "\n")
    return rows, agg
