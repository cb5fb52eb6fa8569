"""shipsim batch: parallel lockstep runs, each in its own namespace, and the result tables."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from shipsim.deploy.batch import aggregate

pytestmark = pytest.mark.integration


def test_random_batch_in_parallel_writes_every_run_and_an_aggregate(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "batch",
            "--random",
            "3",
            "--seed",
            "5",
            "--workers",
            "2",
            "--max-time",
            "8",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    (batch,) = [d for d in tmp_path.iterdir() if d.name.startswith("batch-")]
    rows = list(csv.DictReader((batch / "batch.csv").open()))
    assert [r["run_id"] for r in rows] == ["random-5", "random-6", "random-7"]
    assert all(r["outcome"] in ("timeout", "collision", "completed") for r in rows)
    doc = json.loads((batch / "batch.json").read_text())
    assert doc["aggregate"]["runs"] == 3 and set(doc["aggregate"]) >= {
        "success_rate",
        "collisions",
        "min_clearance_m",
        "sim_time_s",
        "path_length_m",
    }
    for r in rows:  # each run in its own folder and namespace, with its own summary
        s = json.loads((batch / r["run_id"] / "summary.json").read_text())
        assert s["run_id"] == r["run_id"] and s["sim_time_s"] <= 8.5
        run_dir = batch / r["run_id"]  # the recording, not the views (drawn later on demand: --views)
        assert (run_dir / "recording.mcap").exists()
        assert not list(run_dir.glob("*.rrd")) and not (run_dir / "report").exists()
    assert "[" in p.stderr and "3/3" in p.stderr  # the progress bar


#: Columns that depend on the machine, not on the run.
WALL = ("wall_time_s", "real_time_factor")


def _batch(tmp_path, *args) -> list[dict]:
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "batch",
            "--random",
            "3",
            "--seed",
            "11",
            "--workers",
            "2",
            "--max-time",
            "15",
            "--vessel",
            "otter",
            "--out",
            str(tmp_path),
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    (batch,) = [d for d in tmp_path.iterdir() if d.name.startswith("batch-")]
    return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader((batch / "batch.csv").open())]


@pytest.mark.timeout(300)  # two batches, one of them of process stacks: 70-90 s on a loaded machine
def test_a_composed_batch_writes_the_rows_of_a_batch_of_process_stacks(tmp_path):
    composed = _batch(tmp_path / "composed")
    processes = _batch(tmp_path / "processes", "--processes")
    assert composed == processes and len(composed) == 3
    assert {r["outcome"] for r in composed} <= {"completed", "collision", "timeout"}


def test_a_run_after_another_in_the_same_worker_equals_it_in_a_fresh_process(tmp_path):
    """Nothing carries over from run to run in a worker: scenario2 after scenario1 in one
    interpreter gives, message by message, what scenario2 gives in a fresh one."""
    from test_composed import per_key

    from shipsim import sim

    sim.run("scenario1", vessel="otter", max_time=20.0, run_id="w", record=tmp_path / "first.mcap")
    sim.run("scenario2", vessel="otter", max_time=20.0, run_id="w", record=tmp_path / "second.mcap")
    fresh = tmp_path / "fresh.mcap"
    code = (
        "from shipsim import sim; import sys; "
        f"sim.run('scenario2', vessel='otter', max_time=20.0, run_id='w', record={str(fresh)!r})"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
    assert per_key(tmp_path / "second.mcap") == per_key(fresh)


def test_bad_inputs_are_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 1\n")
    for args in (["--random", "0"], [], [str(bad)], ["--random", "2", "scenario1"]):
        p = subprocess.run(
            [sys.executable, "-m", "shipsim", "batch", *args, "--out", str(tmp_path)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 2 and "Traceback" not in p.stderr, args


def test_aggregate_statistics():
    rows = [
        {"outcome": "completed", "min_clearance_m": 1.0, "sim_time_s": 100.0, "path_length_m": 120.0},
        {"outcome": "completed", "min_clearance_m": 2.0, "sim_time_s": 110.0, "path_length_m": 130.0},
        {"outcome": "collision", "min_clearance_m": 0.0, "sim_time_s": 40.0, "path_length_m": 50.0},
        {"outcome": "timeout", "min_clearance_m": 3.0},
    ]
    a = aggregate(rows)
    assert (a["runs"], a["completed"], a["collisions"], a["timeouts"]) == (4, 2, 1, 1)
    assert a["success_rate"] == 0.5 and a["min_clearance_m"]["p50"] == 1.5
    assert a["sim_time_s"] == {"mean": 105.0, "median": 105.0, "min": 100.0, "max": 110.0}
