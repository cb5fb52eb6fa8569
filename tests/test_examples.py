"""Every example in examples/ runs as the docs write it and shows what it claims.

The examples import nothing from shipsim (zenoh, msgpack and numpy only); the tests may.
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import msgpack
import numpy as np
import pytest
from conftest import running_stack, wait_until

from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import VesselState
from shipsim.common.zenoh_config import BusConfig
from shipsim.deploy.launcher import free_port

ROOT = Path(__file__).parents[1]
EXAMPLES = ROOT / "examples"
sys.path.insert(0, str(EXAMPLES))


def _example(name: str, *args: str, **kw) -> subprocess.Popen:
    """``python examples/NAME.py ARGS`` from the repository's root, as the docs run it."""
    return subprocess.Popen(
        [sys.executable, f"examples/{name}.py", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
        **kw,
    )


def _stop(p: subprocess.Popen) -> tuple[str, str]:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        return p.communicate(timeout=10)


def test_every_example_is_tested_and_imports_nothing_from_shipsim():
    import ast

    here = Path(__file__).read_text()
    for path in sorted(EXAMPLES.glob("*.py")):
        mods = [a.name for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Import) for a in n.names]
        mods += [n.module for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.ImportFrom)]
        assert not [m for m in mods if m and m.split(".")[0] in ("shipsim", "common", "services", "deploy")], path
        if path.stem != "outside":  # the helpers every example uses
            assert f'"{path.stem}"' in here, f"no test runs {path.name}"


@pytest.mark.parametrize("scenario_name", ["scenario1", "scenario2"])
def test_the_outside_lidar_sees_what_the_builtin_lidar_sees(scenario_name):
    """Decoded from the wire bytes with msgpack alone, the world gives the same ranges as
    shipsim's own LiDAR (to 1e-9 m; the same rays with and without a return)."""
    import scan_publisher

    from shipsim.common.geometry import primitives
    from shipsim.services.lidar.raycast import Grid
    from shipsim.services.lidar.sensor import Lidar
    from shipsim.services.world import scenario

    sc = scenario.load(scenario_name)
    geometry = msgpack.unpackb(codec.encode(sc.geometry()), raw=False)
    fleet = msgpack.unpackb(codec.encode(sc.fleet()), raw=False)
    edges, circles = scan_publisher.world_of(geometry)
    ours = scan_publisher.Sensor(fleet["vessels"][0]["lidar"])
    builtin = Lidar(sc.fleet().vessels[0].lidar)
    grid = Grid(*primitives(sc.geometry()))
    rng = np.random.default_rng(7)
    x0, x1, y0, y1 = sc.bounds()
    returns = 0
    for _ in range(200):
        x, y, psi = rng.uniform(x0, x1), rng.uniform(y0, y1), rng.uniform(-math.pi, math.pi)
        a, b = ours.scan(edges, circles, x, y, psi), builtin.scan(grid, x, y, psi)
        assert np.array_equal(np.isposinf(a), np.isposinf(b)) and np.array_equal(np.isneginf(a), np.isneginf(b))
        finite = np.isfinite(a)
        assert np.allclose(a[finite], b[finite], rtol=0, atol=1e-9)
        returns += int(finite.sum())
    assert returns > 1000  # the poses saw the obstacles, not only open water


@pytest.mark.integration
@pytest.mark.timeout(420)
def test_the_outside_lidar_replaces_the_builtin_one_and_scenario1_completes_without_contact(tmp_path):
    """The commands of docs/howto/hardware.md ("Replacing a service") (output in tmp_path, no view or figures:
    nothing the run needs). A realtime run: about two minutes of wall time."""
    port = free_port()
    lidar = _example("scan_publisher", "--run", "demo", "--vessel", "own", "--connect", f"tcp/127.0.0.1:{port}")
    try:
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "shipsim",
                "run",
                "scenario1",
                "--mode",
                "realtime",
                "--without",
                "lidar",
                "--router-port",
                str(port),
                "--run-id",
                "demo",
                "--out",
                str(tmp_path),
                "--no-rrd",
                "--no-report",
            ],
            capture_output=True,
            text=True,
            timeout=400,
        )
    finally:
        _, err = _stop(lidar)
    assert "6 obstacles" in err, err
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert run.returncode == 0, run.stderr[-3000:]
    assert summary["outcome"] == "completed" and summary["contacts"] == 0, summary
    assert summary["min_clearance_m"] > 0.5


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """A realtime scenario1 without the autonomy (the vessel is the examples' to drive),
    with an observer of its state; yields (router endpoint, states)."""
    tmp = tmp_path_factory.mktemp("examples")
    with running_stack(
        tmp, "ex", "scenario1", "--mode", "realtime", "--without", "autonomy", "--no-rrd", "--no-report"
    ) as (p, endpoint):
        states: list[VesselState] = []
        with Bus("observer", "ex", BusConfig(connect=[endpoint])) as bus:
            bus.subscribe(keys.state("ex", "own"), VesselState, lambda k, m: states.append(m))
            assert wait_until(lambda: len(states) > 5, 90.0), "the stack did not come up"
            yield endpoint, states, p


def _args(endpoint: str) -> list[str]:
    return ["--run", "ex", "--vessel", "own", "--connect", endpoint]


def test_watch_vessel_prints_one_state_per_simulated_second(stack):
    endpoint, _, _ = stack
    out, err = _example("watch_vessel", *_args(endpoint), "--count", "3").communicate(timeout=60)
    lines = out.splitlines()
    assert len(lines) == 3, (out, err)
    pattern = r"t +([\d.]+) s  x +(-?[\d.]+) m  y +(-?[\d.]+) m  heading +([\d.]+) deg  speed +(-?[\d.]+) m/s"
    times = [float(re.fullmatch(pattern, line).group(1)) for line in lines]
    assert all(b - a >= 1.0 - 1e-9 for a, b in zip(times, times[1:]))


def test_drive_by_hand_turns_the_vessel_to_starboard(stack):
    endpoint, states, p = stack
    before = states[-1]
    drive = _example("drive_by_hand", *_args(endpoint), "--rudder", "25", "--rpm", "538", "--duration", "6")
    _, err = drive.communicate(timeout=60)
    assert drive.returncode == 0, err
    after = states[-1]
    turned = math.degrees(after.psi - before.psi)
    assert turned > 20.0, (before, after)  # positive rudder: heading increases
    assert p.poll() is None, "the run ended (a contact?)"


def test_outside_planner_heads_for_the_goal_clear_of_obstacles(stack):
    endpoint, states, p = stack
    goal = (110.0, 0.0)

    def distance() -> float:
        return math.hypot(goal[0] - states[-1].x, goal[1] - states[-1].y)

    start = distance()
    planner = _example("outside_planner", *_args(endpoint))
    try:
        assert wait_until(
            lambda: distance() < start - 10.0 or planner.poll() is not None or p.poll() is not None, 120.0
        )
    finally:
        _, err = _stop(planner)
    assert "goal (110.0, 0.0)" in err, err
    assert distance() < start - 10.0, (start, distance())
    assert p.poll() is None, "the run ended (a contact?)"


@pytest.mark.parametrize("kind", ["otter", "onrt"])
def test_the_example_planner_sails_scenario1_by_its_import_path(kind):
    """``--planner gap_planner:GapPlanner`` (docs/howto/planner.md), composed: the governor and
    the heading controller work with it as with the paper planner."""
    from shipsim import sim

    module = "gap_planner"
    s = sim.run("scenario1", vessel=kind, planner=f"{module}:GapPlanner")
    assert s["planner"] == "gap" and s["governor"] is True
    assert s["outcome"] == "completed" and s["contacts"] == 0, s
