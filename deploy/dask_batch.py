"""``shipsim batch --dask``: every run of a batch a task on a Dask cluster.

May touch: a Dask client (and, for ``local:N``, a local cluster it starts on 127.0.0.1), the
batch folder (each run's files, as a local batch writes them), stderr (one line per refused
worker). On a worker: a temporary folder, removed after the run.

A task carries what a run needs and no path (no shared filesystem is assumed): the scenario's
TOML text and the text of the GeoJSON files it names, the vessel kind, the time limit and the
client's shipsim version. The worker runs it composed (:func:`shipsim.sim.run`, as a local
batch's workers do, so the same scenario and seed give the same outcome) and returns the row
and the run folder's files (summary, recording) as bytes; the client writes them under the
batch folder and, with ``--views``, draws the views there.

Workers whose shipsim version differs from the client's are refused: no task is sent to them
(each task names the workers it may run on), and a task that reaches one anyway returns an
``error`` row. When a worker dies, the scheduler gives its tasks to the others (Dask retries
a task whose worker died, up to ``distributed.scheduler.allowed-failures`` times); a task that
raises, or that killed every worker it ran on, is the run's ``error`` row. Each run is one
future, so each run gives one row.

Needs the ``cluster`` extra (dask, distributed).
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from shipsim.deploy.batch import error_row, summary_row

#: Seconds to wait for a scheduler to answer before giving up (exit 3).
CONNECT_TIMEOUT = 5.0
#: Seconds to wait, at the start, for at least one worker of this shipsim version.
WORKER_TIMEOUT = 20.0
#: Seconds between two looks at the cluster's workers while runs are pending.
POLL = 1.0

_REMOTE = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]{0,252}[A-Za-z0-9])?):(\d{1,5})$")
_LOCAL = re.compile(r"^local:(\d{1,4})$")


class AddressError(ValueError):
    """A ``--dask`` address that is neither ``local:N`` nor ``tcp://host:port`` (exit 2)."""


class ClusterError(RuntimeError):
    """A scheduler that does not answer, or no worker that may run the batch (exit 3)."""


def parse_address(text: str) -> tuple[str, int | str]:
    """``("local", N)`` for ``local:N`` (N >= 1) or ``("remote", address)`` for
    ``tcp://host:port`` / ``tls://host:port``.

    Raises
    ------
    AddressError
        With a one-line reason.
    """
    if m := _LOCAL.match(text):
        n = int(m.group(1))
        if n < 1:
            raise AddressError(f"--dask {text}: local:N needs N >= 1 workers")
        return "local", n
    m = _REMOTE.match(text)
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise AddressError(f"--dask {text!r}: give a scheduler as tcp://HOST:PORT (port 1-65535) or local:N")
    return "remote", text


def version() -> str:
    """This process's shipsim version (read at call time: what a worker reports)."""
    import shipsim

    return shipsim.__version__


@dataclass(frozen=True)
class RunTask:
    """One run as a task carries it: data only, no path that must exist on the worker.

    Attributes
    ----------
    run_id : str
        The run's id (its folder, its key namespace).
    scenario : str
        The scenario as the batch was given it (the row's ``scenario`` column).
    text : str
        The scenario file's TOML text.
    files : dict of str to str
        The text of every file the scenario names (GeoJSON), by the name written in it.
    vessel : str or None
        Kind of every autonomous vessel.
    max_time : float or None
        Simulated time limit, s.
    autonomy : dict
        ``planner``, ``governor``, ``controller`` as :func:`shipsim.sim.run` takes them (a
        planner given by import path must be importable on the worker).
    version : str
        The client's shipsim version; a worker of another one refuses the task.
    """

    run_id: str
    scenario: str
    text: str
    files: dict[str, str] = field(default_factory=dict)
    vessel: str | None = None
    max_time: float | None = None
    autonomy: dict = field(default_factory=dict)
    version: str = ""


def make_task(
    scenario: str, run_id: str, vessel: str | None, max_time: float | None, autonomy: dict | None = None
) -> RunTask:
    """The task of one run: the scenario file (or built-in) read here, on the client."""
    from shipsim import sim

    text, files = sim.scenario_source(scenario)
    return RunTask(
        run_id=run_id,
        scenario=scenario,
        text=text,
        files=files,
        vessel=vessel,
        max_time=max_time,
        autonomy=dict(autonomy or {}),
        version=version(),
    )


def run_task(task: RunTask) -> dict:
    """Run ``task`` here (on a worker): ``{"row": ..., "files": {relative path: bytes}}``.
    A run that raises is its ``error`` row; so is a task for another shipsim version."""
    from shipsim import sim

    if task.version != version():
        return {
            "row": error_row(
                task.run_id, task.scenario, f"worker has shipsim {version()}, the client {task.version}: refused"
            ),
            "files": {},
        }
    with tempfile.TemporaryDirectory(prefix="shipsim-task-") as tmp:
        run_dir = Path(tmp) / task.run_id
        try:
            loaded = sim.parse_scenario(task.text, task.scenario, task.files)
            summary = sim.run(
                loaded, vessel=task.vessel, max_time=task.max_time, run_id=task.run_id, out=run_dir, **task.autonomy
            )
        except Exception as exc:  # this run's error, the batch goes on
            return {"row": error_row(task.run_id, task.scenario, f"{type(exc).__name__}: {exc}"), "files": {}}
        files = {str(p.relative_to(run_dir)): p.read_bytes() for p in sorted(run_dir.rglob("*")) if p.is_file()}
    return {"row": summary_row(task.run_id, task.scenario, summary), "files": files}


def _write_files(out: Path, run_id: str, files: dict[str, bytes]) -> None:
    """A task's files under ``out/run_id`` (a name that would leave the folder is refused)."""
    run_dir = (out / run_id).resolve()
    for name, data in files.items():
        path = (run_dir / name).resolve()
        if not path.is_relative_to(run_dir):
            raise ValueError(f"{run_id}: a task returned the file name {name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


class Cluster:
    """A connected Dask client (and the local cluster it started): the batch's runner.

    Use :func:`connect`; call the instance as ``run_batch``'s ``runner``.
    """

    def __init__(self, client, say=None) -> None:
        self.client = client
        self.say = say or (lambda line: print(line, file=sys.stderr, flush=True))
        self.versions: dict[str, str] = {}

    def allowed(self) -> list[str]:
        """The workers connected now that have the client's shipsim version (each new one is
        asked its version once; a refused one is named in one line)."""
        workers = set(self.client.nthreads())
        new = sorted(workers - set(self.versions))
        if new:
            answers = self.client.run(version, workers=new, on_error="return")
            for addr in new:
                v = answers.get(addr)
                if isinstance(v, BaseException) or v is None:
                    continue  # gone already, or cannot say: asked again next time
                self.versions[addr] = v
                if v != version():
                    self.say(f"shipsim batch: refused worker {addr}: it has shipsim {v}, this client {version()}")
        return sorted(a for a in workers if self.versions.get(a) == version())

    def wait_for_workers(self, timeout: float = WORKER_TIMEOUT) -> list[str]:
        """Workers that may run the batch, waiting up to ``timeout`` s for a first one."""
        deadline = time.monotonic() + timeout
        while not (ok := self.allowed()):
            if time.monotonic() > deadline:
                refused = sorted(a for a, v in self.versions.items() if v != version())
                raise ClusterError(
                    f"no worker with shipsim {version()} joined within {timeout:.0f} s"
                    + (f" ({len(refused)} refused: other versions)" if refused else "")
                )
            time.sleep(0.2)
        return ok

    def __call__(self, todo, out: Path, vessel, max_time, views: bool, on_row, autonomy=None) -> None:
        """Run ``todo`` (``(scenario, run_id)`` pairs) on the cluster; ``on_row`` per run."""
        import threading

        from shipsim import sim

        allowed = self.wait_for_workers()
        queue = []
        for sc, rid in reversed(todo):
            try:
                queue.append(make_task(sc, rid, vessel, max_time, autonomy))
            except (ValueError, OSError) as exc:  # a file gone since the batch checked it: this run's error
                on_row(error_row(rid, sc, f"{type(exc).__name__}: {exc}"))
        pending: dict = {}  # future -> (task, the workers it may run on)
        attempt = 0
        woken = threading.Event()  # set by each future that ends

        def submit(task: RunTask, workers: list[str]) -> None:
            nonlocal attempt
            attempt += 1
            fut = self.client.submit(
                run_task,
                task,
                key=f"shipsim-run-{task.run_id}-{attempt}-{id(self):x}",
                workers=workers,
                allow_other_workers=False,
                pure=False,
            )
            pending[fut] = (task, frozenset(workers))
            fut.add_done_callback(lambda _: woken.set())

        while queue or pending:
            allowed = self.allowed()
            live = set(allowed)
            for fut, (task, workers) in list(pending.items()):
                if live and not workers & live and not fut.done():  # every worker it may run on is gone
                    del pending[fut]
                    fut.cancel()
                    submit(task, allowed)
            width = 2 * max(1, sum(self.client.nthreads(allowed).values())) if allowed else 0  # runs in flight
            while queue and len(pending) < width:
                submit(queue.pop(), allowed)
            if not pending:
                time.sleep(POLL)
                continue
            woken.wait(POLL)
            woken.clear()
            for fut in [f for f in pending if f.done()]:
                task, _ = pending.pop(fut)
                if fut.status == "finished":
                    result = fut.result()
                    row = result["row"]
                    _write_files(out, task.run_id, result["files"])
                    if views and row.get("outcome") != "error":
                        sim.draw_views(out / task.run_id, task.run_id)
                else:  # raised past run_task, or killed every worker it ran on (KilledWorker)
                    exc = fut.exception() if fut.status == "error" else None
                    row = error_row(
                        task.run_id, task.scenario, f"{type(exc).__name__}: {exc}" if exc else f"task {fut.status}"
                    )
                if row.get("outcome") == "error":
                    (out / f"{task.run_id}.stderr.txt").write_text(row.get("error", "") + "\n")
                fut.release()
                on_row(row)


def _client_within(Client, address: str, timeout: float):
    """A Client of the scheduler at ``address`` or :class:`ClusterError` after ``timeout`` s.
    The Client's own timeout covers the connection, not a peer that accepts it and never
    speaks, so the Client is made in a (daemon) thread that is left behind past the deadline."""
    import threading

    box: dict = {}

    def make() -> None:
        try:
            box["client"] = Client(address, timeout=timeout, set_as_default=True)
        except Exception as exc:  # handed to the caller
            box["error"] = exc

    t = threading.Thread(target=make, name="dask-connect", daemon=True)
    t.start()
    t.join(timeout + 2.0)
    if "client" in box:
        return box["client"]
    why = type(box["error"]).__name__ if "error" in box else "no handshake"
    raise ClusterError(f"no Dask scheduler answers at {address} within {timeout:g} s ({why})")


@contextmanager
def connect(address: str, connect_timeout: float = CONNECT_TIMEOUT):
    """A :class:`Cluster` for ``address`` (``local:N`` starts N single-threaded worker
    processes on 127.0.0.1, stopped on leaving); everything is closed on leaving. The local
    workers are spawned interpreters: a script that calls this needs the usual
    ``if __name__ == "__main__":`` guard.

    Raises
    ------
    AddressError
        A malformed address.
    ClusterError
        The scheduler does not answer within ``connect_timeout`` s.
    """
    kind, where = parse_address(address)
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError("--dask needs the cluster extra: pip install 'shipsim[cluster]'") from None
    local = None
    if kind == "local":
        local = LocalCluster(
            n_workers=where,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address=None,
            worker_dashboard_address=None,
        )
        client = Client(local, set_as_default=True)
    else:
        client = _client_within(Client, where, connect_timeout)
    try:
        yield Cluster(client)
    finally:
        client.close()
        if local is not None:
            local.close()
