"""Closed loop through the real services: ONRT and Otter complete scenario1 and
scenario2 with zero contacts from the world's judge. Each service is its own process."""

from __future__ import annotations

import json
import math
import time

import pytest

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Clearance, Contact, Guidance, VesselState
from shipsim.common.zenoh_config import BusConfig
from shipsim.deploy.launcher import Launcher, ProcessSpec, python_module
from shipsim.services.world import scenario

pytestmark = pytest.mark.integration


def run_closed_loop(tmp_path, router, name, kind, run):
    sc = scenario.load(name)
    steps = int(sc.spec.time_limit * sc.spec.control_hz)
    bus = ["--connect", router]
    specs = [
        ProcessSpec(
            "world",
            python_module("shipsim.services.world", "--run", run, "--scenario", name, "--vessel-kind", kind, *bus),
        ),
        ProcessSpec("dynamics", python_module("shipsim.services.dynamics", "--run", run, "--from-world", *bus)),
        ProcessSpec("lidar", python_module("shipsim.services.lidar", "--run", run, *bus)),
        ProcessSpec("autonomy", python_module("shipsim.services.autonomy", "--run", run, "--vessel", "own", *bus)),
        ProcessSpec(
            "clock",
            python_module(
                "shipsim.services.clock",
                "--run",
                run,
                "--steps",
                str(steps),
                "--start-timeout",
                "90",
                "--step-timeout",
                "10",
                *sum((["--participant", p] for p in ("world", "dynamics", "lidar", "autonomy")), []),
                *bus,
            ),
        ),
    ]
    result = {"scenario": name, "vessel": kind, "contacts": 0, "min_clearance_m": math.inf}
    with Bus("observer", run, BusConfig(connect=[router])) as obs:
        guidance: list[Guidance] = []
        states: list[VesselState] = []
        contacts: list[Contact] = []
        clear: list[Clearance] = []
        obs.subscribe(keys.guidance(run, "own"), Guidance, lambda k, m: guidance.append(m))
        obs.subscribe(keys.state(run, "own"), VesselState, lambda k, m: states.append(m))
        obs.subscribe(keys.contact(run, "own"), Contact, lambda k, m: contacts.append(m))
        obs.subscribe(keys.clearance(run, "own"), Clearance, lambda k, m: clear.append(m))
        t0 = time.monotonic()
        with Launcher(tmp_path / run, grace=3.0) as lx:
            for spec in specs:
                lx.start(spec)
            clock = lx.procs["clock"]
            while time.monotonic() - t0 < 400 and clock.poll() is None:
                if guidance and guidance[-1].mode == "complete":
                    break
                time.sleep(0.05)
            wall = time.monotonic() - t0
            failed = clock.poll() not in (None, 0)
        if failed:
            raise AssertionError((tmp_path / run / "logs" / "clock.log").read_text()[-2000:])
    done = [g for g in guidance if g.mode == "complete"]
    track = sorted({m.stamp: m for m in states}.values(), key=lambda m: m.stamp)
    end = done[0].stamp if done else track[-1].stamp
    track = [m for m in track if m.stamp <= end]
    result.update(
        outcome="completed" if done else "timeout",
        sim_time_s=round(end, 1),
        wall_time_s=round(wall, 1),
        waypoints_reached=max(g.active_waypoint for g in guidance),
        contacts=sum(c.event == "begin" for c in contacts),
        min_clearance_m=round(min(c.min_clearance for c in clear if c.stamp <= end), 2),
        path_length_m=round(sum(math.dist((a.x, a.y), (b.x, b.y)) for a, b in zip(track, track[1:])), 1),
    )
    (tmp_path / f"{name}-{kind}.json").write_text(json.dumps(result))
    print(json.dumps(result))
    return result


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_paper_planner_completes_the_scenario_without_contact(tmp_path, router, name, kind):
    r = run_closed_loop(tmp_path, router, name, kind, f"cl-{name[-1]}-{kind}")
    assert r["outcome"] == "completed", r
    assert r["contacts"] == 0 and r["min_clearance_m"] > 0.5, r
    sc = scenario.load(name)
    v = sc.spec.vessels[0]
    assert r["waypoints_reached"] == len(v.mission.waypoints) + 1
    straight = sum(
        math.dist(a, b) for a, b in zip([v.start, *v.mission.waypoints], [*v.mission.waypoints, v.mission.goal])
    )
    assert straight < r["path_length_m"] < 1.4 * straight
