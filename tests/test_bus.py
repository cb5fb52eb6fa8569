"""The bus: typed publish/subscribe, rejection counting, health, liveliness, clean close."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest
import zenoh

from conftest import wait_until
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import ActuatorCommand, Health, TwinShaft

pytestmark = pytest.mark.integration
HELPERS = Path(__file__).parent / "helpers"


def cmd(vid="v1", seq=0, port=1.0):
    return ActuatorCommand(
        stamp=0.0, seq=seq, vessel_id=vid, actuators=TwinShaft(shaft_speed_port=port, shaft_speed_starboard=2.0)
    )


def test_typed_messages_arrive_decoded(peer_config):
    with Bus("a", "r1", peer_config()) as a, Bus("b", "r1", peer_config()) as b:
        q = b.subscribe_queue(keys.cmd("r1", "v1"), ActuatorCommand)
        pub = a.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        assert wait_until(lambda: (pub.put(cmd(seq=pub.next_seq())), q.qsize() > 0)[1], 5.0)
        key, msg = q.get(1.0)
        assert key == "shipsim/r1/vessel/v1/cmd" and isinstance(msg, ActuatorCommand)
        assert msg.actuators.shaft_speed_port == 1.0
        assert a.counters.published >= 1 and b.counters.received >= 1


def test_publisher_declares_encoding(peer_config):
    with Bus("a", "r1", peer_config()) as a, Bus("b", "r1", peer_config()) as b:
        seen = []
        b.session.declare_subscriber(keys.cmd("r1", "v1"), lambda s: seen.append(str(s.encoding)))
        pub = a.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        assert wait_until(lambda: (pub.put(cmd()), bool(seen))[1], 5.0)
        assert seen[0] == "application/msgpack;shipsim.ActuatorCommand/1"


def test_publisher_refuses_other_types(peer_config):
    with Bus("a", "r1", peer_config()) as a:
        pub = a.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        with pytest.raises(TypeError):
            pub.put(Health(stamp=0, service="x", state="ok", pid=1, uptime=0, received=0, rejected=0, published=0))


def test_bad_payloads_are_counted_and_the_subscriber_keeps_serving(peer_config):
    bad = [
        b"",
        b"\xc1",
        b"\x93\x01\x02\x03",
        codec.encode(cmd())[:-3],
        codec.encode(Health(stamp=0, service="x", state="ok", pid=1, uptime=0, received=0, rejected=0, published=0)),
        codec.encode(cmd(vid="other")),
    ]
    with Bus("a", "r1", peer_config()) as a, Bus("b", "r1", peer_config()) as b:
        q = b.subscribe_queue(
            keys.cmd("r1", "v1"),
            ActuatorCommand,
            check=lambda k, m: None if m.vessel_id == "v1" else f"vessel id {m.vessel_id}",
        )
        raw = a.session.declare_publisher(keys.cmd("r1", "v1"), congestion_control=zenoh.CongestionControl.BLOCK)
        pub = a.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        assert wait_until(lambda: (pub.put(cmd(seq=99)), q.qsize() > 0)[1], 5.0)
        while q.get(0.2):
            pass
        b.counters.received = 0
        rounds = 50
        for i in range(rounds):
            for p in bad:
                raw.put(p)
            pub.put(cmd(seq=i, port=float(i)))
        assert wait_until(lambda: b.counters.received >= rounds, 10.0)
        assert wait_until(lambda: b.counters.rejected == rounds * len(bad), 5.0)
        got = [q.get(1.0)[1].seq for _ in range(rounds)]
        assert got == list(range(rounds))  # every valid one, in order
        assert b.counters.last_error.endswith("message of vessel 'other' on the key of 'v1'")  # the last bad one
        raw.undeclare()


def test_every_malformed_payload_of_every_kind_is_counted_rejected_once_without_any_check(peer_config):
    """N malformed payloads of every kind (tests/helpers/malformed.py: random bytes, truncated,
    not a map, missing field, wrong schema, another vessel's id, NaN, bad arrays, huge
    strings), on keys of every owner kind, to typed subscribers that pass no ``check`` (as
    the supervisor's): rejected == N for each, received == 0, the handler never called."""
    import numpy as np

    from helpers.malformed import GENERATORS, payloads
    from shipsim.common.messages import LidarScan, Mission, Point2, StepDone, VesselState

    state = VesselState(
        stamp=1.0,
        vessel_id="v1",
        kind="otter",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
    )
    scan = LidarScan(
        stamp=1.0,
        vessel_id="v1",
        angle_first=np.pi,
        angle_increment=-np.pi / 180,
        range_min=0.2,
        range_max=40.0,
        ranges=np.full(360, 10.0, "<f4"),
    )
    mission = Mission(
        stamp=0.0, vessel_id="v1", waypoints=np.zeros((2, 2)), goal=Point2(x=1.0, y=2.0), acceptance_radius=1.0
    )
    cases = [
        (keys.state("r1", "v1"), state),
        (keys.cmd("r1", "v1"), cmd()),
        (keys.scan("r1", "v1"), scan),
        (keys.mission("r1", "v1"), mission),
        (keys.done("r1", "w1"), StepDone(stamp=1.0, service="w1", step=3)),
    ]
    n = len(GENERATORS) * 30
    with Bus("a", "r1", peer_config()) as a, Bus("b", "r1", peer_config()) as b:
        handled = []
        for key, template in cases:
            b.subscribe(key, type(template), lambda k, m: handled.append(m))
        probe = StepDone(stamp=1.0, service="w1", step=0)  # on the last key subscribed: all are matched
        pub = a.publisher(keys.done("r1", "w1"), StepDone)
        assert wait_until(lambda: (pub.put(probe), b.counters.received > 0)[1], 5.0)
        time.sleep(0.2)
        base_received, base_rejected, handled[:] = b.counters.received, b.counters.rejected, []
        for i, (key, template) in enumerate(cases):
            raw = a.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            for payload in payloads(template, n, seed=i):
                raw.put(payload)
            raw.undeclare()
        total = n * len(cases)
        assert wait_until(lambda: b.counters.rejected - base_rejected >= total, 20.0)
        time.sleep(0.2)
        assert b.counters.rejected - base_rejected == total
        assert b.counters.received == base_received and handled == []


def test_a_valid_message_on_another_owners_key_is_rejected_and_counted(peer_config):
    from shipsim.common.bus import key_mismatch
    from shipsim.common.messages import StepDone

    assert key_mismatch(keys.cmd("r1", "v1"), cmd(vid="v2")) == "message of vessel 'v2' on the key of 'v1'"
    assert key_mismatch(keys.cmd("r1", "v1"), cmd(vid="v1")) is None
    assert key_mismatch(keys.done("r1", "lidar"), StepDone(stamp=0.0, service="world", step=1))
    assert key_mismatch(
        keys.health("r1", "lidar"),
        Health(stamp=0, service="world", state="ok", pid=1, uptime=0, received=0, rejected=0, published=0),
    )
    assert key_mismatch("shipsim/r1/world/fleet", cmd(vid="v2")) is None  # keys of nobody in particular
    with Bus("a", "r1", peer_config()) as a, Bus("liar", "r1", peer_config()) as liar:
        liar.session.declare_queryable(
            keys.health("r1", "lidar"),
            lambda q: q.reply(
                keys.health("r1", "lidar"),
                codec.encode(
                    Health(stamp=0, service="world", state="ok", pid=1, uptime=0, received=0, rejected=0, published=0)
                ),
            ),
        )
        time.sleep(0.3)
        assert a.query(keys.health("r1", "lidar"), Health, timeout=1.0) == []  # a forged reply is not taken
        assert a.counters.rejected == 1 and "service 'world'" in a.counters.last_error


def test_handler_exception_does_not_stop_the_subscription(peer_config):
    with Bus("a", "r1", peer_config()) as a, Bus("b", "r1", peer_config()) as b:
        calls = []

        def handler(key, msg):
            calls.append(msg.seq)
            raise RuntimeError("boom")

        b.subscribe(keys.cmd("r1", "v1"), ActuatorCommand, handler)
        pub = a.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        assert wait_until(lambda: (pub.put(cmd(seq=pub.next_seq())), len(calls) >= 3)[1], 5.0)
        assert "boom" in b.counters.last_error


def test_health_queryable_reports_counters(peer_config):
    with Bus("a", "r1", peer_config()) as a, Bus("svc1", "r1", peer_config()) as b:
        b.set_details(lambda: {"failsafe": True, "step": 4})
        b.counters.add("received", 5)
        b.counters.error("something bad")
        replies = []
        assert wait_until(lambda: bool(replies.extend(a.query(keys.health("r1", "svc1"), Health)) or replies), 5.0)
        h = replies[0]
        assert (h.service, h.received, h.rejected, h.last_error) == ("svc1", 5, 1, "something bad")
        assert h.details == {"failsafe": True, "step": 4} and h.state == "starting"
        b.announce()
        assert a.query(keys.health("r1", "svc1"), Health)[0].state == "ok"


def test_liveliness_token_appears_and_vanishes(peer_config):
    events = []
    with Bus("watcher", "r1", peer_config()) as w:
        w.watch_liveliness(keys.alive_any("r1"), lambda k, alive: events.append((k, alive)))
        b = Bus("svc2", "r1", peer_config())
        b.announce()
        assert wait_until(lambda: (keys.alive("r1", "svc2"), True) in events, 5.0)
        b.close()
        assert wait_until(lambda: (keys.alive("r1", "svc2"), False) in events, 5.0)


def test_ids_with_wildcards_are_refused_before_any_key_is_built():
    with pytest.raises(keys.InvalidIdError):
        Bus("bad*name", "r1")
    with pytest.raises(keys.InvalidIdError):
        Bus("ok", "run/x")


def test_two_processes_exchange_typed_messages_through_a_router(router, procs):
    n = 20
    listener = procs([sys.executable, str(HELPERS / "listener.py"), "rX", "boat1", router, str(n)], text=True)
    talker = procs([sys.executable, str(HELPERS / "talker.py"), "rX", "boat1", router, str(n)], text=True)
    out, err = listener.communicate(timeout=60)
    assert listener.returncode == 0, err
    lines = [json.loads(line) for line in out.splitlines()]
    msgs, tail = lines[:-1], lines[-1]
    assert [m["seq"] for m in msgs] == list(range(n))
    assert all(m["key"] == "shipsim/rX/vessel/boat1/state" and m["x"] == m["seq"] for m in msgs)
    assert tail == {"rejected": 0, "received": n}
    talker.terminate()
    talker.wait(timeout=10)
    assert talker.returncode == 0


def test_a_process_with_open_subscribers_exits_promptly_on_sigterm(router, procs):
    code = f"""
import sys
from shipsim.common.bus import Bus
from shipsim.common.service import stop_event
from shipsim.common.zenoh_config import BusConfig
from shipsim.common.messages import VesselState
stop = stop_event()
bus = Bus("sleeper", "r1", BusConfig(mode="peer", connect=["{router}"]))
try:
    bus.subscribe("shipsim/r1/**", None, lambda k, m: None)
    bus.announce()
    print("ready", flush=True)
    stop.wait()
finally:
    bus.close()
"""
    p = procs([sys.executable, "-c", code], text=True)
    assert p.stdout.readline().strip() == "ready"
    t0 = time.monotonic()
    p.terminate()
    p.wait(timeout=10)
    assert p.returncode == 0 and time.monotonic() - t0 < 5.0


def test_a_forgotten_close_does_not_hang_the_interpreter_at_exit(router, procs):
    code = f"""
from shipsim.common.bus import Bus
from shipsim.common.messages import VesselState
from shipsim.common.zenoh_config import BusConfig
bus = Bus("forgetful", "r1", BusConfig(mode="peer", connect=["{router}"]))
bus.subscribe("shipsim/r1/**", None, lambda k, m: None)
bus.subscribe_queue("shipsim/r1/vessel/a/state", VesselState)
bus.watch_liveliness("shipsim/r1/svc/*/alive", lambda k, alive: None)
bus.announce()
print("leaving", flush=True)
"""
    p = procs([sys.executable, "-c", code], text=True)
    p.wait(timeout=20)  # zenoh's callback threads are non-daemon: without the exit hook this hangs
    assert p.returncode == 0 and p.stdout.read().strip() == "leaving"
