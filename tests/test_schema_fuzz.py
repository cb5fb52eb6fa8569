"""Property-based fuzz from the JSON Schemas: schema-valid payloads with extreme values on
every key the services subscribe to, from a separate Zenoh session, on a realtime run.

The rule: any payload that decodes is handled (no service crashes: every one keeps its
pid, no log holds a traceback), and any that is rejected is counted (each service's rejected count grows by exactly
the payloads its own subscriptions refuse, computed here in-process with the same decoder,
key check and service checks). The payloads come from the files ``shipsim schema --out``
writes (tests/helpers/schema_payloads.py); ``benchmarks/fuzz_schemas.py`` is the longer run.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys

import pytest
import zenoh

from conftest import running_stack, wait_until
from helpers.schema_payloads import (
    RUN_SERVICES,
    draw_payloads,
    expected_in_realtime,
    expected_rejection,
    load_schemas,
    realtime_subscriptions,
    sendable,
)
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Health, Verdict
from shipsim.common.zenoh_config import BusConfig
from shipsim.deploy.launcher import free_port, wait_for_port

RUN = "sfz"
VID = "own"
PER_KEY = 60  # CI: bounded (the whole test stays well under a minute); the benchmark sends more


#: Phase 1: keys whose valid messages cannot end a run. Phase 2: states, guidance and
#: contacts, which could if their stamps were believed (a state stamped past the time limit,
#: a contact that begins, a guidance that says "complete"): in realtime every guarded
#: subscriber rejects a stamp far from the run's clock (common/stamps.py), so none ends it.
PHASE1, PHASE2 = realtime_subscriptions(RUN, VID, actuators="twin_shaft")  # the Otter's
SERVICES = RUN_SERVICES


def _payloads(schema: dict, n: int) -> list[bytes]:
    return draw_payloads(schema, n, vessel_id=VID, service="world")


@pytest.fixture(scope="module")
def schemas(tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("schemas")
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "schema", "--out", str(out)], capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 0, p.stderr
    return load_schemas(out)


def test_the_generator_makes_schema_valid_payloads_of_every_kind_with_extremes(schemas):
    """In-process: what the generator makes decodes as far as the schema goes (right schema
    name, every required field, stamps within range), a good share is fully valid, and the
    extremes are there (stamps at 0 and at the largest, seq at 2^64-1)."""
    import msgpack

    from shipsim.common.messages import MAX_STAMP, REGISTRY

    assert set(REGISTRY) <= set(schemas)  # (the scenario file's schema is there too)
    seqs: set = set()
    for name in REGISTRY:
        schema = schemas[name]
        payloads = _payloads(schema, 60)
        docs = [msgpack.unpackb(p, raw=False) for p in payloads]
        assert all(d["schema"] == name and 0 <= d["stamp"] <= MAX_STAMP for d in docs), name
        assert {0, MAX_STAMP} <= {d["stamp"] for d in docs}, name
        seqs |= {d.get("seq") for d in docs}
        valid = sum(not expected_rejection(p, "shipsim/x/y", REGISTRY[name]) for p in payloads)
        assert valid >= len(payloads) // 4, (name, valid)
    assert {0, 2**64 - 1} <= seqs


class _Fuzzer:
    """A stray client's session on a running stack: sends the payloads of a phase and
    reads what each service counted."""

    def __init__(self, bus: Bus, schemas: dict, services: tuple[str, ...]) -> None:
        self.bus, self.schemas, self.services = bus, schemas, services
        self.verdicts: list[Verdict] = []  # the world's: the run's clock (nobody here sends one)
        bus.subscribe(keys.verdict(bus.run), Verdict, lambda k, m: self.verdicts.append(m))
        self.sent: dict[str, int] = {}
        self.expected = dict.fromkeys(services, 0)
        self.before: dict[str, Health] = {}

    def clock(self) -> float:
        """The run's simulation time as the world last judged it, s."""
        return self.verdicts[-1].stamp if self.verdicts else 0.0

    def health(self) -> dict[str, Health]:
        return {h.service: h for h in self.bus.query(keys.health_any(self.bus.run), Health, timeout=1.0)}

    def up(self, run_dir) -> dict:
        """Wait for every service (its liveliness token: it comes after its subscriptions;
        the supervisor has none, and subscribes before it starts the autonomy); the pids."""
        alive: set[str] = set()
        self.bus.watch_liveliness(
            keys.alive_any(self.bus.run), lambda key, up: up and alive.add(keys.service_of_alive_key(key) or "")
        )
        assert wait_until(lambda: set(self.services) - {"supervisor"} <= alive, 60.0), "the stack is up"
        assert wait_until(lambda: set(self.services) <= set(self.health()), 30.0), "every service answers"
        self.before = self.health()
        return self.pids(run_dir)

    def pids(self, run_dir) -> dict[str, int]:
        table = json.loads((run_dir / "services.json").read_text())
        return {s: table[s]["pid"] for s in self.services if s in table}

    def send(self, phase) -> None:
        """Every key's payloads; the rejections each service must count are added up. A
        message whose stamp runs with the simulation is rejected by every guarded subscriber
        whatever else it holds, as long as its stamp is far from the run's clock (a stamp near
        it would depend on the guard's state: those few are not sent)."""
        for topic, key, message_type, subscribers in phase:
            payloads = [
                p
                for p in _payloads(self.schemas[message_type.SCHEMA], PER_KEY)
                if sendable(p, message_type, self.clock())
            ]
            pub = self.bus.session.declare_publisher(
                key,
                encoding=zenoh.Encoding(codec.encoding_of(message_type)),
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
            for payload in payloads:
                pub.put(payload)
                for svc, check in subscribers.items():
                    if svc in self.expected:
                        self.expected[svc] += expected_in_realtime(payload, key, message_type, check, svc)
            pub.undeclare()
            self.sent[topic] = len(payloads)

    def counted(self) -> dict[str, int]:
        h = self.health()
        return {svc: h[svc].rejected - self.before[svc].rejected for svc in self.services if svc in h}


def _no_traceback(run_dir) -> None:
    for log in (run_dir / "logs").glob("*.log"):
        assert not re.search(r"Traceback|CRITICAL", log.read_text()), f"{log.name}:\n{log.read_text()[-3000:]}"


@pytest.mark.integration
def test_schema_valid_extremes_on_every_subscribed_key_are_handled_or_counted(schemas, tmp_path):
    """``shipsim run`` in realtime (the supervisor is a subscriber too): phase 1, then phase 2."""
    with running_stack(tmp_path, RUN, "scenario2", "--vessel", "otter", "--mode", "realtime", "--max-time", "300") as (
        p,
        router,
    ):
        run_dir = tmp_path / RUN
        with Bus("stray", RUN, BusConfig(connect=[router])) as bus:
            fz = _Fuzzer(bus, schemas, SERVICES)
            pids = fz.up(run_dir)
            fz.send(PHASE1)
            assert wait_until(lambda: fz.counted() == fz.expected, 30.0), (fz.counted(), fz.expected)
            assert fz.health()["recorder"].details["unrepresentable_stamps"] == 0  # schema-valid stamps fit MCAP
            assert fz.pids(run_dir) == pids, "no service restarted"
            assert p.poll() is None, "phase 1 holds nothing the supervisor ends a run on"
            fz.send(PHASE2)
            assert wait_until(lambda: fz.counted() == fz.expected, 30.0), (fz.counted(), fz.expected)
            assert p.poll() is None, "no lying stamp, contact or guidance ended the run"
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=90)[1]
    outcome = next((line for line in err.splitlines() if re.match(r"(completed|collision|timeout|error): ", line)), "")
    print(f"\nschema fuzz: sent {fz.sent}; rejections expected {fz.expected}; the run: {outcome}")
    assert p.returncode == 130 and "interrupted" in err, err  # still going when stopped: never 3 (a service died)
    assert "restarted" not in err and "exited with status" not in err, err
    assert "Traceback" not in err, err  # the supervisor, and the report it draws from the recording
    _no_traceback(run_dir)


@pytest.mark.integration
def test_schema_valid_states_guidance_and_contacts_are_handled_or_counted_by_a_stack_that_runs_on(schemas, tmp_path):
    """Phase 2 on ``shipsim up`` (realtime, no scenario end: nothing ends it early): every
    service keeps its pid and counts exactly what its subscriptions refuse."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    run = "sfzu"
    launch = tmp_path / "fuzz.toml"
    launch.write_text(f"""
run = "{run}"
mode = "realtime"
out = "{tmp_path / "runs"}"
[router]
listen = "{endpoint}"
[restart]
limit = 5
[[services]]
service = "recorder"
args = ["--out", "{tmp_path / "rec.mcap"}"]
[[services]]
service = "world"
args = ["--scenario", "scenario1", "--vessel-kind", "otter"]
[[services]]
service = "dynamics"
[[services]]
service = "lidar"
[[services]]
service = "autonomy"
vessels = ["{VID}"]
[[services]]
service = "viewer"
args = ["--rrd", "{tmp_path / "view.rrd"}"]
""")
    services = tuple(s for s in SERVICES if s != "supervisor")
    _, phase2 = realtime_subscriptions(run, VID, actuators="twin_shaft")
    p = subprocess.Popen(
        [sys.executable, "-m", "shipsim", "up", str(launch)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    run_dir = tmp_path / "runs" / run
    try:
        assert wait_for_port("127.0.0.1", port, 30), "the router listens"
        with Bus("stray", run, BusConfig(connect=[endpoint])) as bus:
            fz = _Fuzzer(bus, schemas, services)
            pids = fz.up(run_dir)
            fz.send(phase2)
            assert wait_until(lambda: fz.counted() == fz.expected, 30.0), (fz.counted(), fz.expected)
            assert fz.pids(run_dir) == pids, "no service restarted"
            assert p.poll() is None
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
    print(f"\nschema fuzz (up): sent {fz.sent}; rejections counted {fz.expected}")
    assert p.returncode == 0, err
    assert "is gone" not in err and "restart" not in err, err
    _no_traceback(run_dir)
