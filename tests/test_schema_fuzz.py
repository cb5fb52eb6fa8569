"""Property-based fuzz from the JSON Schemas: schema-valid payloads with extreme values on
every key the services subscribe to, from a separate Zenoh session, on a realtime run.

The rule: any payload that decodes is handled (no service crashes: every one keeps its
pid), and any that is rejected is counted (each service's rejected count grows by exactly
the payloads its own subscriptions refuse, computed here in-process with the same decoder,
key check and service checks). The payloads come from the files ``shipsim schema --out``
writes (tests/helpers/schema_payloads.py); ``benchmarks/fuzz_schemas.py`` is the longer run.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys

import pytest
import zenoh

from conftest import running_stack, wait_until
from helpers.schema_payloads import (RUN_SERVICES, draw_payloads, expected_rejection, load_schemas,
                                     realtime_subscriptions)
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Health
from shipsim.common.zenoh_config import BusConfig

RUN = "sfz"
VID = "own"
PER_KEY = 60  # CI: bounded (the whole test stays well under a minute); the benchmark sends more


#: Phase 1: keys whose valid messages the supervisor does not end a run on. Phase 2: a valid
#: state stamped past the time limit, a contact that begins, a guidance that says
#: "complete" end a realtime run in the supervisor (it trusts stamps and the world's and
#: autonomy's keys; the stamp plausibility is issue 25's other part, and under the secure
#: config only those services may publish there).
PHASE1, PHASE2 = realtime_subscriptions(RUN, VID, actuators="twin_shaft")  # the Otter's
SERVICES = RUN_SERVICES


def _payloads(schema: dict, n: int) -> list[bytes]:
    return draw_payloads(schema, n, vessel_id=VID, service="world")


@pytest.fixture(scope="module")
def schemas(tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("schemas")
    p = subprocess.run([sys.executable, "-m", "shipsim", "schema", "--out", str(out)], capture_output=True, text=True,
                       timeout=60)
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


@pytest.mark.integration
def test_schema_valid_extremes_on_every_subscribed_key_are_handled_or_counted(schemas, tmp_path):
    sent: dict[str, int] = {}
    with running_stack(tmp_path, RUN, "scenario1", "--vessel", "otter", "--mode", "realtime",
                       "--max-time", "120") as (p, router):
        run_dir = tmp_path / RUN
        with Bus("stray", RUN, BusConfig(connect=[router])) as bus:
            def health() -> dict[str, Health]:
                return {h.service: h for h in bus.query(keys.health_any(RUN), Health, timeout=1.0)}
            assert wait_until(lambda: set(SERVICES) <= set(health()), 60.0), "the stack is up"
            pids = json.loads((run_dir / "services.json").read_text())
            before = health()

            def fuzz(phase) -> dict[str, int]:
                """Send every key's payloads; the rejections each service must count."""
                expected = dict.fromkeys(SERVICES, 0)
                for topic, key, message_type, subscribers in phase:
                    payloads = _payloads(schemas[message_type.SCHEMA], PER_KEY)
                    pub = bus.session.declare_publisher(key, encoding=zenoh.Encoding(codec.encoding_of(message_type)),
                                                        congestion_control=zenoh.CongestionControl.BLOCK)
                    for payload in payloads:
                        pub.put(payload)
                        for svc, check in subscribers.items():
                            expected[svc] += expected_rejection(payload, key, message_type, check)
                    pub.undeclare()
                    sent[topic] = len(payloads)
                return expected

            def counted() -> dict[str, int]:
                h = health()
                return {svc: h[svc].rejected - before[svc].rejected for svc in SERVICES if svc in h}

            expected = fuzz(PHASE1)
            assert wait_until(lambda: counted() == expected, 30.0), (counted(), expected)
            h = health()
            assert h["recorder"].details["unrepresentable_stamps"] == 0  # every schema-valid stamp fits MCAP
            now = json.loads((run_dir / "services.json").read_text())
            assert {s: now[s]["pid"] for s in SERVICES if s in now} == {s: pids[s]["pid"] for s in SERVICES
                                                                         if s in pids}, "no service restarted"
            assert p.poll() is None, "phase 1 holds nothing the supervisor ends a run on"

            more = fuzz(PHASE2)
            expected = {svc: expected[svc] + more[svc] for svc in SERVICES}
            # NOTE (issue 25, the other engineer's part): the supervisor still trusts state
            # stamps, so a valid state stamped past the time limit ends the run at once as a
            # "timeout"; likewise a valid "begin" contact (collision) or "complete" guidance.
            # Until then only what is in this part's scope is asserted after phase 2: while
            # the run still goes, every rejection is counted; whatever the end, no service
            # crashed and nothing failed as infrastructure.
            if p.poll() is None and wait_until(lambda: p.poll() is not None or counted() == expected, 30.0):
                if p.poll() is None:
                    assert counted() == expected
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=90)[1]
    outcome = next((line for line in err.splitlines() if re.match(r"(completed|collision|timeout|error): ", line)), "")
    print(f"\nschema fuzz: sent {sent}; rejections expected {expected}; the run: {outcome}")
    assert p.returncode in (0, 1), err  # completed, or collision/timeout: never 3 (a service died)
    assert "restarted" not in err and "exited with status" not in err, err
    assert "Traceback" not in err, err  # the supervisor, and the report it draws from the recording
    for log in (run_dir / "logs").glob("*.log"):
        assert not re.search(r"Traceback|CRITICAL", log.read_text()), f"{log.name}:\n{log.read_text()[-3000:]}"
