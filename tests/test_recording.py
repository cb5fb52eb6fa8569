"""The recording: every message as sent (MCAP), lockstep determinism, crash safety."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import defaultdict

import pytest

from conftest import wait_until
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Health, TwinShaft, VesselState
from shipsim.common.zenoh_config import BusConfig
from shipsim.common.lockstep import DEFAULT_WINDOW
from shipsim.common.mcapfile import read

pytestmark = pytest.mark.integration


def _run(tmp_path, run_id, *extra, max_time: float = 15.0):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--vessel",
            "otter",
            "--max-time",
            str(max_time),
            "--out",
            str(tmp_path),
            "--run-id",
            run_id,
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 1, p.stderr  # a timeout by --max-time
    by_topic = defaultdict(list)
    for m in read(tmp_path / run_id / "recording.mcap"):
        by_topic[m.topic.split("/", 2)[2]].append(m)
    return by_topic


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """One process-per-service run of 15 s with the defaults, shared by the tests that read it
    (each process run costs 10-20 s of the suite)."""
    return _run(tmp_path_factory.mktemp("default"), "det-a")


def test_same_scenario_and_seed_give_the_same_recording_message_by_message(tmp_path, default_run):
    a = default_run
    b = _run(tmp_path, "det-a")
    assert set(a) == set(b) and {
        "vessel/own/state",
        "vessel/own/scan",
        "vessel/own/cmd",
        "vessel/own/guidance",
        "vessel/own/clearance",
        "clock/tick",
        "world/geometry",
    } <= set(a)
    for served in ("world/geometry", "world/fleet", "mission/own"):
        assert len(a[served]) == len(b[served]) == 1, served  # exactly once, never lost
    for topic in a:
        if topic.startswith("clock/"):  # the clock's keys follow the wall clock: a tick sent again
            continue  # after a wait on a loaded machine is answered again; every other key is compared
        n = min(len(a[topic]), len(b[topic]))  # the supervisor stops both at about the same tick
        assert n > 0 and abs(len(a[topic]) - len(b[topic])) <= 3, topic
        assert [m.data for m in a[topic][:n]] == [m.data for m in b[topic][:n]], topic
        assert [m.publish_time for m in a[topic][:n]] == [m.publish_time for m in b[topic][:n]], topic
    states = [codec.decode(m.data) for m in a["vessel/own/state"]]
    assert states[-1].x > 10 and [s.stamp for s in states] == sorted(s.stamp for s in states)
    c = _run(tmp_path, "det-c", "--seed", "99", "--compose", "all", max_time=0.5)  # no noise in scenario1: the seed
    # changes the Fleet only (and the seed reaches the world in any hosting)
    assert codec.decode(c["world/fleet"][0].data).seed == 99


def test_the_lockstep_window_changes_no_output(tmp_path, default_run):
    """A tick per step (--window 1, the design's base protocol) and the default window of
    several steps per tick (10) give the same messages, byte for byte, on every key but the
    clock's own."""
    assert DEFAULT_WINDOW == 10
    one = _run(tmp_path, "det-a", "--window", "1")
    many = default_run
    data = {t for t in one if not t.startswith("clock/")}
    assert data == {t for t in many if not t.startswith("clock/")} and "vessel/own/cmd" in data
    for topic in data:
        n = min(len(one[topic]), len(many[topic]))
        assert n > 0 and abs(len(one[topic]) - len(many[topic])) <= 12, topic  # stopped within a window
        assert [m.data for m in one[topic][:n]] == [m.data for m in many[topic][:n]], topic
    assert len(one["clock/tick"]) >= 140 and len(many["clock/tick"]) <= 20  # 151 steps: 151 ticks, 16 ticks
    # one report per tick: a tick the clock sent again (it waited long on a loaded machine) is
    # recorded once (the same bytes) but answered again, so count the steps reported
    reported = {codec.decode(m.data).step for m in many["clock/done/lidar"]}
    assert len(many["clock/tick"]) - 1 <= len(reported) <= len(many["clock/tick"])


def test_every_message_is_kept_as_sent_with_its_schema(default_run):
    rec = default_run
    for msgs in rec.values():
        for m in msgs[:5]:
            msg = codec.decode(m.data)
            assert m.schema == msg.SCHEMA and m.publish_time == round(msg.stamp * 1e9)
    assert all(msgs[0].log_time <= msgs[-1].log_time for msgs in rec.values())


def test_served_messages_published_before_the_recorder_started_are_recorded_once(tmp_path, router, procs):
    from shipsim.common.messages import WorldGeometry

    out = tmp_path / "late.mcap"
    geometry = WorldGeometry(stamp=0.0, seq=0, obstacles=[], x_min=0.0, x_max=10.0, y_min=0.0, y_max=10.0)
    with Bus("world", "late", BusConfig(connect=[router])) as world:
        world.serve(keys.geometry("late"), geometry)  # its one publication goes to nobody
        world.announce()
        rec = procs(
            [sys.executable, "-m", "shipsim.services.recorder", "--run", "late", "--out", str(out), "--connect", router]
        )
        with Bus("probe", "late", BusConfig(connect=[router])) as probe:

            def recorded() -> int:
                h = probe.query(keys.health("late", "recorder"), Health, timeout=0.5)
                return h[0].details.get("recorded", 0) if h else 0

            assert wait_until(lambda: recorded() >= 1, 30.0)
            world.publisher(keys.geometry("late"), WorldGeometry).put(geometry)  # the same again: deduplicated
            time.sleep(0.5)
            rec.send_signal(signal.SIGTERM)
            rec.wait(timeout=10)
    got = [m for m in read(out) if m.topic.endswith("world/geometry")]
    assert len(got) == 1 and codec.decode(got[0].data) == geometry


def test_a_killed_recorder_leaves_a_readable_file(tmp_path, router, procs):
    out = tmp_path / "r.mcap"
    rec = procs(
        [sys.executable, "-m", "shipsim.services.recorder", "--run", "rk", "--out", str(out), "--connect", router]
    )
    with Bus("talker", "rk", BusConfig(connect=[router])) as bus:
        assert wait_until(lambda: bool(bus.query(keys.health("rk", "recorder"), Health, timeout=0.5)), 30.0)
        pub = bus.publisher(keys.state("rk", "v"), VesselState)
        sent = 0
        t0 = time.monotonic()
        while time.monotonic() - t0 < 3.0:
            pub.put(
                VesselState(
                    stamp=sent * 0.01,
                    seq=sent,
                    vessel_id="v",
                    kind="otter",
                    x=float(sent),
                    y=0.0,
                    psi=0.0,
                    actuators=TwinShaft(shaft_speed_port=1.0, shaft_speed_starboard=1.0),
                )
            )
            sent += 1
            time.sleep(0.01)
        os.killpg(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
    got = [codec.decode(m.data) for m in read(out)]
    assert len(got) >= sent * (1.5 / 3.0)  # at most about the last second lost
    assert [m.seq for m in got] == list(range(len(got)))  # in order, no gap
