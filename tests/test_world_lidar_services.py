"""World, LiDAR and dynamics as processes in lockstep: geometry served, scans exact, the judge
sees the collision."""

from __future__ import annotations

import math
import queue
import sys
import time

import numpy as np
import pytest

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.geometry import primitives
from shipsim.common.messages import (
    Verdict,
    ActuatorCommand,
    Clearance,
    Contact,
    Fleet,
    LidarScan,
    Mission,
    TwinShaft,
    VesselState,
    WorldGeometry,
)
from shipsim.common.zenoh_config import BusConfig
from shipsim.services.lidar.raycast import Grid
from shipsim.services.lidar.sensor import Lidar

pytestmark = pytest.mark.integration


def _svc(module, run, router, *args):
    return [sys.executable, "-m", module, "--run", run, "--connect", router, *args]


def test_straight_into_the_buoy_seen_by_lidar_judged_by_the_world(router, procs):
    run = "wl1"
    steps = 150
    procs(_svc("shipsim.services.world", run, router, "--scenario", "scenario1", "--vessel-kind", "otter"))
    procs(_svc("shipsim.services.lidar", run, router))
    procs(_svc("shipsim.services.dynamics", run, router, "--from-world"))
    clock_argv = _svc(
        "shipsim.services.clock", run, router, "--steps", str(steps), "--step-timeout", "10", "--start-timeout", "60"
    )
    for p in ("world", "lidar", "dynamics"):
        clock_argv += ["--participant", p]
    with Bus("pilot", run, BusConfig(connect=[router])) as pilot:
        inbox: queue.Queue = queue.Queue()
        clear, contacts = [], []
        for key, typ in ((keys.state(run, "own"), VesselState), (keys.scan(run, "own"), LidarScan)):
            pilot.subscribe(key, typ, lambda k, m: inbox.put(m))
        pilot.subscribe(keys.clearance(run, "own"), Clearance, lambda k, m: clear.append(m))
        pilot.subscribe(keys.contact(run, "own"), Contact, lambda k, m: contacts.append(m))
        cmd = pilot.publisher(keys.cmd(run, "own"), ActuatorCommand)
        clock = procs(clock_argv, text=True)
        states, scans = {}, {}
        deadline = time.monotonic() + 150
        verdicts = []
        pilot.subscribe(keys.verdict(run), Verdict, lambda k, m: verdicts.append(m))
        while time.monotonic() < deadline and clock.poll() is None:
            try:
                m = inbox.get(timeout=0.5)
            except queue.Empty:
                continue
            if isinstance(m, VesselState):
                if m.stamp not in states:
                    states[m.stamp] = m
                    cmd.put(
                        ActuatorCommand(
                            stamp=m.stamp,
                            vessel_id="own",
                            actuators=TwinShaft(shaft_speed_port=100.0, shaft_speed_starboard=100.0),
                        )
                    )
            else:
                scans[m.stamp] = m
        clock.wait(timeout=60)
        assert clock.returncode == 0, clock.stderr.read()
        geometry = pilot.query(keys.geometry(run), WorldGeometry)[0]
        fleet = pilot.query(keys.fleet(run), Fleet)[0]
        mission = pilot.query(keys.mission(run, "own"), Mission)[0]
        time.sleep(0.5)
    assert fleet.vessels[0].kind == "otter" and mission.goal.x == 110.0
    # the world's verdict ends the run at the step of the first contact, before the limit:
    # no state, scan or clearance stamped after it, and one verdict per step
    end = next(v for v in verdicts if v.outcome != "running")
    assert end.outcome == "collision" and end.decided_by == "own" and 50 < end.step < steps - 1
    assert [v.step for v in verdicts] == list(range(end.step + 1))
    assert sorted(scans) == sorted(states) and len(scans) == end.step + 1
    assert max(states) == pytest.approx(end.stamp)
    # every scan is exactly what the raycaster gives from that state
    seg, circ = primitives(geometry)
    grid = Grid(seg, circ)
    lidar = Lidar(fleet.vessels[0].lidar)
    for t in sorted(scans)[::15]:
        s = states[t]
        np.testing.assert_array_equal(scans[t].ranges, lidar.scan(grid, s.x, s.y, s.psi))
    # dead ahead the buoy comes closer: the ray at bearing 0 shortens as the boat goes north
    ahead = [scans[t].ranges[len(scans[t].ranges) // 2] for t in sorted(scans)[:60]]  # bearing 0
    assert np.isfinite(ahead).all() and ahead[0] > ahead[30] > ahead[59]
    # the judge: clearance each step, then the contact with the buoy
    assert len({c.stamp for c in clear}) == end.step + 1
    assert [c.other_id for c in contacts if c.event == "begin"][0] == "buoy"
    hit = next(c for c in contacts if c.event == "begin")
    assert hit.stamp == end.stamp
    bow_at_hit = states[hit.stamp].x + 1.0
    assert bow_at_hit == pytest.approx(20.0 - math.sqrt(2.5**2 - 0.8**2), abs=0.35)
    assert min(c.min_clearance for c in clear) == 0.0 and any(c.in_contact for c in clear)


TWO_VESSELS = """
name = "facing"
[[obstacles]]
kind = "circle"
id = "far"
center = [100, 100]
radius = 1
[[vessels]]
id = "a"
kind = "otter"
start = [0, 0]
heading_deg = 0
[vessels.mission]
goal = [50, 0]
[[vessels]]
id = "b"
kind = "onrt"
start = [20, 0]
heading_deg = 90
[vessels.mission]
goal = [50, 50]
"""


def _two_vessel_run(router, procs, tmp_path, run, mode):
    f = tmp_path / "facing.toml"
    f.write_text(TWO_VESSELS)
    extra = ["--mode", mode]
    procs(_svc("shipsim.services.world", run, router, "--scenario", str(f), *extra))
    procs(_svc("shipsim.services.lidar", run, router, *extra))
    procs(
        _svc(
            "shipsim.services.dynamics",
            run,
            router,
            "--from-world",
            "--no-await",
            "a",
            "--no-await",
            "b",
            *extra,
            *(["--cmd-timeout", "30"] if mode == "realtime" else []),
        )
    )


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_two_vessels_see_and_judge_each_other(router, procs, tmp_path, mode):
    run = f"wl2{mode[0]}"
    _two_vessel_run(router, procs, tmp_path, run, mode)
    if mode == "lockstep":
        argv = _svc("shipsim.services.clock", run, router, "--steps", "20", "--start-timeout", "60")
        for p in ("world", "lidar", "dynamics"):
            argv += ["--participant", p]
        clock = procs(argv, text=True)
    with Bus("observer", run, BusConfig(connect=[router])) as obs:
        scans, clears = [], []
        obs.subscribe(keys.scan(run, "a"), LidarScan, lambda k, m: scans.append(m))
        obs.subscribe(keys.clearance(run, "a"), Clearance, lambda k, m: clears.append(m))
        deadline = time.monotonic() + 60
        while (len(scans) < 15 or len(clears) < 15) and time.monotonic() < deadline:
            time.sleep(0.1)
        if mode == "lockstep":
            clock.wait(timeout=60)
            assert clock.returncode == 0, clock.stderr.read()
    assert len(scans) >= 15 and len(clears) >= 15
    # a's bow ray meets b's hull side: b lies beam-on 20 m north, half-beam 0.192 m
    ahead = scans[-1].ranges[len(scans[-1].ranges) // 2]
    assert ahead == pytest.approx(20.0 - 0.192, abs=0.05)  # (in realtime both drift a little)
    c = clears[-1]
    assert c.nearest_id == "b" and c.min_clearance == pytest.approx(20.0 - 0.192 - 1.0, abs=0.05)
    if mode == "realtime":
        stamps = [s.stamp for s in scans]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        assert 6.0 < rate < 14.0  # the LiDAR's 10 Hz, paced by the wall clock
