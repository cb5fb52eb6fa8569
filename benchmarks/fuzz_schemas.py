"""The schema fuzz, long form: schema-valid payloads with extreme values on every key the
services of a realtime run subscribe to, from a separate Zenoh session; prints one JSON
object.

``python -m benchmarks.fuzz_schemas [--per-key N] [--seed S] [--only TOPIC ...] [--stack up] [--keep DIR]``

The CI form is ``tests/test_schema_fuzz.py`` (a bounded, derandomized count); this one
sends ``--per-key`` payloads (default 2000) per key drawn with ``--seed``, from the files
``shipsim schema --out`` writes (``tests/helpers/schema_payloads.py``), to ``shipsim run
scenario1 --vessel otter --mode realtime``. Keys go in two phases: first those whose valid
messages the supervisor does not end a run on (cmd, scan, clearance, mission, geometry,
fleet), then state, guidance and contact, which could end the run if their stamps were
believed (every guarded subscriber rejects a stamp far from the run's clock; only such are
sent); ``--stack up`` sends them to ``shipsim up`` instead (the same
services, realtime, no supervisor and no scenario end). The result says, per service: the rejections expected (the
same decoder, key check and service checks, in-process), those it counted, whether its
pid changed; and how the run ended. A measurement, not a test: nothing here passes or fails.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the generator lives with the tests (it needs the test extra)

from helpers.schema_payloads import (  # noqa: E402
    RUN_SERVICES,
    draw_payloads,
    expected_in_realtime,
    load_schemas,  # noqa: E402
    realtime_subscriptions,
    sendable,
)

RUN, VID = "fuzzbench", "own"
#: ``--stack up``: the services of ``shipsim run`` (realtime), but no supervisor.
UP_LAUNCH = """
run = "{run}"
mode = "realtime"
out = "{out}"
[router]
listen = "{router}"
[[services]]
service = "recorder"
args = ["--out", "{out}/{run}/recording.mcap"]
[[services]]
service = "world"
args = ["--scenario", "scenario1", "--vessel-kind", "otter"]
[[services]]
service = "dynamics"
[[services]]
service = "lidar"
[[services]]
service = "autonomy"
vessels = ["{vid}"]
[[services]]
service = "viewer"
args = ["--rrd", "{out}/{run}/view.rrd"]
"""


def _wait(predicate, timeout: float, interval: float = 0.2) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.fuzz_schemas", description=__doc__.split("\n\n")[0])
    p.add_argument("--per-key", type=int, default=2000, help="payloads per key (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="hypothesis seed of the payloads (default %(default)s)")
    p.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="TOPIC",
        help="fuzz only these topics (cmd, scan, clearance, mission, geometry, fleet, state, guidance, "
        "contact; repeatable)",
    )
    p.add_argument(
        "--stack",
        choices=("run", "up"),
        default="run",
        help="shipsim run (with its supervisor, default) or shipsim up (no scenario end)",
    )
    p.add_argument(
        "--keep",
        type=Path,
        default=None,
        metavar="DIR",
        help="write the run folder into DIR and keep it (default: a temporary folder, removed)",
    )
    args = p.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="fuzz-schemas-"))
    try:
        return _fuzz(args, work, args.keep or work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _fuzz(args, work: Path, out: Path) -> int:
    import zenoh

    from shipsim.common import codec, keys
    from shipsim.common.bus import Bus
    from shipsim.common.messages import Health, Verdict
    from shipsim.common.zenoh_config import BusConfig
    from shipsim.deploy.launcher import free_port

    subprocess.run(
        [sys.executable, "-m", "shipsim", "schema", "--out", str(work / "schemas")], check=True, capture_output=True
    )
    schemas = load_schemas(work / "schemas")
    phase1, phase2 = realtime_subscriptions(RUN, VID, actuators="twin_shaft")
    phases = [[k for k in phase if not args.only or k[0] in args.only] for phase in (phase1, phase2)]
    port = free_port()
    router = f"tcp/127.0.0.1:{port}"
    services = RUN_SERVICES if args.stack == "run" else tuple(s for s in RUN_SERVICES if s != "supervisor")
    if args.stack == "run":
        argv = [
            "run",
            "scenario1",
            "--vessel",
            "otter",
            "--mode",
            "realtime",
            "--max-time",
            "600",
            "--router-port",
            str(port),
            "--run-id",
            RUN,
            "--out",
            str(out),
        ]
    else:
        launch = work / "fuzz.toml"
        launch.write_text(UP_LAUNCH.format(run=RUN, out=out, router=router, vid=VID))
        argv = ["up", str(launch)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "shipsim", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    result: dict = {
        "name": "fuzz_schemas",
        "stack": args.stack,
        "per_key": args.per_key,
        "seed": args.seed,
        "sent": {},
        "expected_rejections": dict.fromkeys(services, 0),
        "phases": [],
    }
    t0 = time.monotonic()
    with Bus("stray", RUN, BusConfig(connect=[router])) as bus:
        verdicts: list = []  # the world's: the run's clock
        bus.subscribe(keys.verdict(RUN), Verdict, lambda k, m: verdicts.append(m))

        def health() -> dict:
            return {h.service: h for h in bus.query(keys.health_any(RUN), Health, timeout=1.0)}

        if not _wait(lambda: set(services) <= set(health()), 120.0):
            result["error"] = "the stack did not come up"
            return _finish(result, proc, out, t0)
        before = health()
        pids = json.loads((out / RUN / "services.json").read_text())
        expected = result["expected_rejections"]
        for n, phase in enumerate(phases, 1):
            for topic, key, message_type, subscribers in phase:
                clock = verdicts[-1].stamp if verdicts else 0.0
                payloads = [
                    p
                    for p in draw_payloads(
                        schemas[message_type.SCHEMA], args.per_key, vessel_id=VID, service="world", seed=args.seed
                    )
                    if sendable(p, message_type, clock)
                ]
                pub = bus.session.declare_publisher(
                    key,
                    encoding=zenoh.Encoding(codec.encoding_of(message_type)),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
                for payload in payloads:
                    pub.put(payload)
                    for svc, check in subscribers.items():
                        if svc in expected:
                            expected[svc] += expected_in_realtime(payload, key, message_type, check, svc)
                pub.undeclare()
                result["sent"][topic] = len(payloads)

            def counted() -> dict:
                h = health()
                return {s: h[s].rejected - before[s].rejected for s in services if s in h}

            _wait(lambda: proc.poll() is not None or counted() == expected, 120.0)
            now = json.loads((out / RUN / "services.json").read_text())
            going = proc.poll() is None
            got = counted() if going else None
            result["phases"].append(
                {
                    "phase": n,
                    "topics": [k[0] for k in phase],
                    "run_still_going": going,
                    "expected_so_far": dict(expected),
                    "counted_rejections": got,
                    "counted_equals_expected": got == expected if going else None,
                    "restarted": sorted(
                        s for s in services if s in now and s in pids and now[s]["pid"] != pids[s]["pid"]
                    ),
                }
            )
    return _finish(result, proc, out, t0)


def _finish(result: dict, proc: subprocess.Popen, out: Path, t0: float) -> int:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        err = proc.communicate(timeout=120)[1]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        err = proc.communicate(timeout=10)[1]
    logs = out / RUN / "logs"
    result.update(
        exit_status=proc.returncode,
        outcome=next(
            (
                line
                for line in err.splitlines()
                if line.split(":")[0] in ("completed", "collision", "stuck", "timeout", "error")
            ),
            None,
        ),
        tracebacks={
            f.stem: f.read_text().count("Traceback") for f in sorted(logs.glob("*.log")) if "Traceback" in f.read_text()
        }
        if logs.exists()
        else {},
        supervisor_traceback="Traceback" in err,
        wall_s=round(time.monotonic() - t0, 1),
    )
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
