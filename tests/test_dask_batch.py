"""shipsim batch --dask: runs as tasks on a Dask cluster, the same rows as a local batch;
refused workers of another version; a worker killed mid-batch loses nothing; --resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import wait_until
from shipsim.common.ports import free_port, wait_for_port
from shipsim.deploy import dask_batch
from shipsim.deploy.batch import read_rows, run_batch

pytestmark = pytest.mark.integration

HELPERS = Path(__file__).parent / "helpers"
#: Columns that depend on the machine, not on the run.
WALL = ("wall_time_s", "real_time_factor")
#: The worlds of these tests: 3 random Otter worlds cut at 15 s simulated.
WORLDS = ("--random", "3", "--seed", "11", "--vessel", "otter", "--max-time", "15")


def _batch(procs, out: Path, *args: str, timeout: float = 240) -> tuple[subprocess.CompletedProcess, Path | None]:
    """``shipsim batch ARGS --out OUT`` in its own process group (killed at teardown, whatever
    happens); the result and the batch folder (None when none was made)."""
    p = procs([sys.executable, "-m", "shipsim", "batch", *args, "--out", str(out)], text=True)
    stdout, stderr = p.communicate(timeout=timeout)
    folders = sorted(out.glob("batch-*")) if out.exists() else []
    return subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr), (folders[-1] if folders else None)


def _rows(folder: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader((folder / "batch.csv").open())]


def _summary(run_dir: Path) -> dict:
    return {k: v for k, v in json.loads((run_dir / "summary.json").read_text()).items() if k not in WALL}


@pytest.fixture(scope="module")
def local_batch(tmp_path_factory):
    """The local (composed) batch of WORLDS: its folder."""
    out = tmp_path_factory.mktemp("local")
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "batch", *WORLDS, "--workers", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    (folder,) = out.glob("batch-*")
    return folder


@pytest.fixture
def scheduler(procs, tmp_path):
    """A ``dask scheduler`` process on a free 127.0.0.1 port; yields its address and a function
    that starts a ``dask worker`` process for it (own process groups, all killed at teardown)."""
    port = free_port()
    log = (tmp_path / "scheduler.log").open("w")
    p = procs(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--no-dashboard",
        ],
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    assert wait_for_port("127.0.0.1", port, 60, alive=lambda: p.poll() is None), "the scheduler did not start"
    address = f"tcp://127.0.0.1:{port}"

    def worker(name: str, *extra: str, env: dict | None = None) -> subprocess.Popen:
        wlog = (tmp_path / f"worker-{name}.log").open("w")
        nanny = [] if "--nanny" in extra else ["--no-nanny"]  # by default the worker is the process itself
        return procs(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_worker",
                address,
                "--name",
                name,
                "--nthreads",
                "1",
                *nanny,
                "--host",
                "127.0.0.1",
                "--no-dashboard",
                "--death-timeout",
                "60",
                *extra,
            ],
            stdout=subprocess.DEVNULL,
            stderr=wlog,
            env=env or {},
        )

    yield address, worker
    log.close()


def _wait_for_workers(address: str, names: set[str], timeout: float = 90) -> dict[str, str]:
    """Wait until the workers called ``names`` joined the scheduler; their addresses by name."""
    from distributed import Client

    with Client(address, timeout=10, set_as_default=False) as c:

        def joined():
            return {w["name"]: a for a, w in c.scheduler_info(n_workers=-1)["workers"].items()}

        assert wait_until(lambda: names <= set(joined()), timeout, 0.2), f"workers {names} did not join"
        return joined()


# --- addresses, exit statuses --------------------------------------------------------------


@pytest.mark.parametrize(
    "text, parsed",
    [
        ("local:2", ("local", 2)),
        ("tcp://127.0.0.1:8786", ("remote", None)),
        ("tcp://sim-3.lab.example:8786", ("remote", None)),
        ("tls://[::1]:8786", ("remote", None)),
    ],
)
def test_addresses_parse(text, parsed):
    kind, where = dask_batch.parse_address(text)
    assert kind == parsed[0] and where == (parsed[1] if kind == "local" else text)


@pytest.mark.parametrize(
    "text",
    [
        "local:0",
        "local:",
        "local:x",
        "tcp://host",
        "tcp://:8786",
        "tcp://h:0",
        "tcp://h:70000",
        "http://h:8786",
        "h:8786",
        "",
        "tcp://h:8786/x",
    ],
)
def test_malformed_addresses_are_refused(text):
    with pytest.raises(dask_batch.AddressError):
        dask_batch.parse_address(text)


def test_a_malformed_address_is_exit_2_with_one_line_and_nothing_written(procs, tmp_path):
    for text in ("tcp://nohost", "local:0", "8786"):
        p, folder = _batch(procs, tmp_path, *WORLDS, "--dask", text, timeout=60)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "--dask" in p.stderr, p.stderr
        assert folder is None


def test_a_scheduler_that_does_not_answer_is_exit_3_within_seconds(procs, tmp_path):
    """A port that accepts connections and never speaks (the handshake never comes), and a
    port where nothing listens: one line, exit 3, in seconds, no batch folder."""
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        for port in (silent.getsockname()[1], free_port()):
            t0 = time.monotonic()
            p, folder = _batch(procs, tmp_path, *WORLDS, "--dask", f"tcp://127.0.0.1:{port}", timeout=60)
            assert p.returncode == 3, p.stderr
            assert p.stderr.strip().splitlines() == [p.stderr.strip()] and "no Dask scheduler answers" in p.stderr
            assert time.monotonic() - t0 < 30 and folder is None


# --- the same batch on a cluster -------------------------------------------------------------


def test_a_local_dask_cluster_writes_the_rows_and_files_of_a_local_batch(procs, tmp_path, local_batch):
    p, folder = _batch(procs, tmp_path, *WORLDS, "--dask", "local:2", "--views")
    assert p.returncode == 0, p.stderr
    assert _rows(folder) == _rows(local_batch) and len(_rows(folder)) == 3
    assert "3/3" in p.stderr and "[" in p.stderr  # the progress bar
    doc, ref = (json.loads((f / "batch.json").read_text()) for f in (folder, local_batch))
    assert {k: v for k, v in doc["aggregate"].items() if k != "wall_time_s"} == ref["aggregate"]
    for r in _rows(folder):  # each run's files written by the client, as a local batch has them
        run_dir = folder / r["run_id"]
        assert _summary(run_dir) == _summary(local_batch / r["run_id"])
        assert (run_dir / "recording.mcap").stat().st_size > 1000
        assert (run_dir / f"{r['run_id']}.rrd").exists()  # --views: drawn on the client


def test_a_task_carries_the_scenario_and_its_files_not_paths(tmp_path):
    """The worker needs no file of the client: a scenario importing GeoJSON runs from the
    task alone after both files are gone."""
    (tmp_path / "coast.geojson").write_text(
        '{"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[40, -30], [40, -10]]}}'
    )
    (tmp_path / "s.toml").write_text(
        'name = "coast"\n[[obstacles]]\nkind = "geojson"\nid = "coast"\n'
        'file = "coast.geojson"\nthickness = 2\n[[vessels]]\nid = "v"\n'
        'kind = "otter"\nstart = [0, 0]\n[vessels.mission]\ngoal = [60, 0]\n'
    )
    task = dask_batch.make_task(str(tmp_path / "s.toml"), "coast-0", None, 5.0)
    (tmp_path / "coast.geojson").unlink()
    (tmp_path / "s.toml").unlink()
    result = dask_batch.run_task(task)
    assert result["row"]["outcome"] == "timeout" and result["row"]["sim_time_s"] == pytest.approx(5.0)
    assert set(result["files"]) == {"recording.mcap", "summary.json"}
    assert json.loads(result["files"]["summary.json"])["run_id"] == "coast-0"


def test_a_run_that_raises_is_an_error_row_with_its_message_and_the_batch_goes_on(tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    from shipsim import sim

    real = sim.run

    def flaky(scenario, **kw):
        if kw["run_id"] == "scenario2-1":
            raise RuntimeError("the autonomy lost its parameters")
        return real(scenario, **kw)

    monkeypatch.setattr(sim, "run", flaky)
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as lc,
        Client(lc, set_as_default=False) as client,
    ):
        rows, agg = run_batch(
            [("scenario1", "scenario1-0"), ("scenario2", "scenario2-1"), ("scenario1", "again-2")],
            tmp_path,
            1,
            max_time=3.0,
            progress=lambda line: None,
            runner=dask_batch.Cluster(client, say=lambda line: None),
        )
    by = {r["run_id"]: r for r in rows}
    assert by["scenario2-1"]["outcome"] == "error" and "lost its parameters" in by["scenario2-1"]["error"]
    assert "lost its parameters" in (tmp_path / "scenario2-1.stderr.txt").read_text()
    assert by["scenario1-0"]["outcome"] == by["again-2"]["outcome"] == "timeout" and agg["errors"] == 1
    assert [r["run_id"] for r in read_rows(tmp_path)] == ["again-2", "scenario1-0", "scenario2-1"]


def test_a_task_for_another_version_is_refused_by_the_worker(monkeypatch):
    import shipsim

    task = dask_batch.make_task("scenario1", "s-0", None, 1.0)
    monkeypatch.setattr(shipsim, "__version__", "9.9.9")
    row = dask_batch.run_task(task)["row"]
    assert row["outcome"] == "error" and "refused" in row["error"] and "9.9.9" in row["error"]


# --- separate processes: a scheduler and workers ---------------------------------------------


@pytest.mark.timeout(300)
def test_workers_of_another_version_are_refused(procs, tmp_path, scheduler):
    address, worker = scheduler
    worker("old", "--preload", str(HELPERS / "dask_other_version.py"))
    addrs = _wait_for_workers(address, {"old"})
    p, _ = _batch(procs, tmp_path / "a", *WORLDS, "--dask", address, timeout=120)
    assert p.returncode == 3, p.stderr
    assert f"refused worker {addrs['old']}: it has shipsim 0.0.0+other" in p.stderr
    assert "no worker with shipsim" in p.stderr and "Traceback" not in p.stderr
    worker("new")  # beside a worker of this version the batch runs, on it alone
    _wait_for_workers(address, {"old", "new"})
    p, folder = _batch(procs, tmp_path / "b", *WORLDS, "--dask", address)
    assert p.returncode == 0, p.stderr
    assert f"refused worker {addrs['old']}" in p.stderr
    rows = _rows(folder)  # a run on the old worker would be an error row ("refused")
    assert len(rows) == 3 and all(r["outcome"] in ("completed", "collision", "timeout") for r in rows)


@pytest.mark.timeout(300)
def test_a_worker_killed_while_it_holds_a_task_loses_nothing(procs, tmp_path, scheduler, local_batch):
    address, worker = scheduler
    markers = tmp_path / "markers"
    markers.mkdir()
    doomed = worker("doomed", "--preload", str(HELPERS / "dask_hold.py"), env={"SHIPSIM_TEST_MARKERS": str(markers)})
    worker("survivor")
    _wait_for_workers(address, {"doomed", "survivor"})
    p = procs(
        [sys.executable, "-m", "shipsim", "batch", *WORLDS, "--dask", address, "--out", str(tmp_path / "out")],
        text=True,
    )
    # the doomed worker holds a task: its run wrote the marker (with the worker's pid) and waits
    assert wait_until(lambda: any(markers.iterdir()), 120, 0.1), "the doomed worker never got a task"
    (marker,) = list(markers.iterdir())
    held, pid = marker.name.rsplit(".", 1)
    assert int(pid) == doomed.pid
    os.killpg(doomed.pid, signal.SIGKILL)
    stdout, stderr = p.communicate(timeout=180)
    assert p.returncode == 0, stderr
    (folder,) = (tmp_path / "out").glob("batch-*")
    rows = _rows(folder)
    assert sorted(r["run_id"] for r in rows) == ["random-11", "random-12", "random-13"]  # each exactly once
    assert held in {r["run_id"] for r in rows}
    assert rows == _rows(local_batch)  # the run retried on the survivor, the same outcome as locally


@pytest.mark.timeout(300)
def test_runs_held_by_the_only_worker_go_to_its_restarted_successor(procs, tmp_path, scheduler, local_batch):
    """`dask worker` with its nanny: the worker process is killed while it holds a run, the
    nanny starts a new one (a new address); the tasks meant for the old address are sent to
    the new worker and every run appears once."""
    address, worker = scheduler
    markers = tmp_path / "markers"
    markers.mkdir()
    worker(
        "only",
        "--nanny",
        "--preload",
        str(HELPERS / "dask_hold.py"),
        env={"SHIPSIM_TEST_MARKERS": str(markers), "SHIPSIM_TEST_HOLD_ONCE": "1"},
    )
    first = _wait_for_workers(address, {"only"})["only"]
    p = procs(
        [sys.executable, "-m", "shipsim", "batch", *WORLDS, "--dask", address, "--out", str(tmp_path / "out")],
        text=True,
    )
    assert wait_until(lambda: any(markers.iterdir()), 120, 0.1), "the worker never got a task"
    (marker,) = list(markers.iterdir())
    os.kill(int(marker.name.rsplit(".", 1)[1]), signal.SIGKILL)  # the worker process, not its nanny
    _, stderr = p.communicate(timeout=180)
    assert p.returncode == 0, stderr
    assert _wait_for_workers(address, {"only"})["only"] != first  # its successor ran them
    (folder,) = (tmp_path / "out").glob("batch-*")
    assert _rows(folder) == _rows(local_batch)


# --- resume ----------------------------------------------------------------------------------


def test_resume_skips_the_runs_already_in_batch_csv(procs, tmp_path, local_batch):
    """An interrupted local batch (its last row cut short, one run not in batch.csv) carries
    on: only the missing run is run again; the tables end as the full batch's."""
    import shutil

    folder = tmp_path / local_batch.name
    shutil.copytree(local_batch, folder)
    lines = (folder / "batch.csv").read_text().splitlines(keepends=True)
    (folder / "batch.csv").write_text("".join(lines[:3]) + lines[3][:20])  # header, 2 rows, a cut line
    shutil.rmtree(folder / "random-13")
    (folder / "batch.json").unlink()
    kept = {r: (folder / r / "recording.mcap").stat().st_mtime_ns for r in ("random-11", "random-12")}
    p = procs([sys.executable, "-m", "shipsim", "batch", *WORLDS, "--resume", str(folder)], text=True)
    _, stderr = p.communicate(timeout=240)
    assert p.returncode == 0, stderr
    assert "resuming: 2 of 3 runs" in stderr and "3/3 random-13" in stderr and "random-11:" not in stderr
    assert {r: (folder / r / "recording.mcap").stat().st_mtime_ns for r in kept} == kept  # not run again
    assert _rows(folder) == _rows(local_batch)
    assert json.loads((folder / "batch.json").read_text())["aggregate"]["runs"] == 3


def test_resume_of_another_batch_or_no_batch_is_exit_2(procs, tmp_path, local_batch):
    for args in (
        [*WORLDS[:-1], "20", "--resume", str(local_batch)],  # another time limit
        [
            "--random",
            "4",
            "--seed",
            "11",
            "--vessel",
            "otter",
            "--max-time",
            "15",
            "--resume",
            str(local_batch),
        ],  # other runs
        [*WORLDS, "--resume", str(tmp_path)],
    ):  # not a batch folder
        p = procs([sys.executable, "-m", "shipsim", "batch", *args], text=True)
        _, stderr = p.communicate(timeout=60)
        assert p.returncode == 2 and len(stderr.strip().splitlines()) == 1 and "--resume" in stderr, (args, stderr)
