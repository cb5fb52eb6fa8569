"""shipsim run: the main job, end to end, and its exit status."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import lockstep_stack, orphans, pid_alive

pytestmark = pytest.mark.integration


def shipsim_run(tmp_path, *args, timeout=300):
    return subprocess.run(
        [sys.executable, "-m", "shipsim", "run", *args, "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_scenario1_completes_and_writes_the_summary(tmp_path):
    p = shipsim_run(tmp_path, "scenario1", "--vessel", "otter", "--run-id", "r1")
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "r1" / "summary.json").read_text())
    for key in (
        "scenario",
        "vessel",
        "mode",
        "seed",
        "outcome",
        "waypoints_reached",
        "waypoints_total",
        "contacts",
        "min_clearance_m",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "path_length_m",
        "mean_abs_heading_error_deg",
    ):
        assert key in s, key
    assert (s["scenario"], s["vessel"], s["mode"], s["outcome"]) == ("scenario1", "otter", "lockstep", "completed")
    assert s["contacts"] == 0 and s["waypoints_reached"] == s["waypoints_total"] == 1
    assert s["real_time_factor"] > 3 and 0 < s["mean_abs_heading_error_deg"] < 45
    table = json.loads((tmp_path / "r1" / "services.json").read_text())
    assert {"router", "world", "dynamics", "lidar", "autonomy", "clock"} <= set(table)
    assert len({r["pid"] for r in table.values()}) == len(table)
    assert not [name for name, r in table.items() if pid_alive(r["pid"])], "no process left behind"
    assert "t = " in p.stderr and "completed" in p.stderr
    for name in ("trajectory", "min_distance", "heading", "actuators"):
        png = tmp_path / "r1" / "report" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    # and from the recording alone
    (tmp_path / "r1" / "report" / "heading.png").unlink()
    again = subprocess.run(
        [sys.executable, "-m", "shipsim", "report", str(tmp_path / "r1")], capture_output=True, text=True, timeout=120
    )
    assert again.returncode == 0 and (tmp_path / "r1" / "report" / "heading.png").exists()
    bad = subprocess.run(
        [sys.executable, "-m", "shipsim", "report", str(tmp_path / "nope")], capture_output=True, text=True, timeout=60
    )
    assert bad.returncode == 2 and "recording.mcap not found" in bad.stderr


def test_a_drifting_vessel_that_hits_a_wall_is_a_collision(tmp_path):
    f = tmp_path / "crash.toml"
    f.write_text("""
name = "crash"
time_limit = 60
[[obstacles]]
kind = "wall"
id = "quay"
points = [[3, -20], [3, 20]]
thickness = 1
[[vessels]]
id = "drifter"
kind = "otter"
start = [0, 0]
speed = 2.0
autonomous = false
[vessels.mission]
goal = [30, 30]
""")
    p = shipsim_run(tmp_path, str(f), "--run-id", "c1")
    assert p.returncode == 1, p.stderr
    s = json.loads((tmp_path / "c1" / "summary.json").read_text())
    assert s["outcome"] == "collision" and s["contacts"] == 1 and s["min_clearance_m"] == 0.0


def test_two_vessels_that_meet_are_one_collision_not_two(tmp_path):
    f = tmp_path / "meet.toml"
    f.write_text("""
name = "meet"
time_limit = 30
[[vessels]]
id = "east"
kind = "otter"
start = [0, -2.5]
heading_deg = 90
speed = 2.0
autonomous = false
[vessels.mission]
goal = [30, 30]
[[vessels]]
id = "west"
kind = "otter"
start = [0, 2.5]
heading_deg = 270
speed = 2.0
autonomous = false
[vessels.mission]
goal = [30, -30]
""")
    p = shipsim_run(tmp_path, str(f), "--no-rrd", "--run-id", "m1")
    assert p.returncode == 1, p.stderr
    s = json.loads((tmp_path / "m1" / "summary.json").read_text())
    assert s["outcome"] == "collision" and s["contacts"] == 1  # one event, seen from both hulls


def test_time_limit_is_a_timeout(tmp_path):
    p = shipsim_run(tmp_path, "scenario2", "--max-time", "5", "--run-id", "t1")
    assert p.returncode == 1, p.stderr
    s = json.loads((tmp_path / "t1" / "summary.json").read_text())
    assert s["outcome"] == "timeout" and s["sim_time_s"] == 5.0
    # the world ended it at the step of the limit, and nothing is stamped after it
    from shipsim.common import codec
    from shipsim.common.mcapfile import read

    msgs = [codec.decode(m.data) for m in read(tmp_path / "t1" / "recording.mcap") if "/svc/" not in m.topic]
    verdicts = [m for m in msgs if type(m).__name__ == "Verdict"]
    assert [v.outcome for v in verdicts][-2:] == ["running", "timeout"] and verdicts[-1].step == 50
    assert max(m.stamp for m in msgs) == 5.0


def test_bad_scenario_file_is_exit_2_with_a_readable_message(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('name = "bad"\n[[vessels]]\nid = "v"\nkind = "sub"\n')
    p = shipsim_run(tmp_path, str(f))
    assert p.returncode == 2 and str(f) in p.stderr and "kind" in p.stderr and "Traceback" not in p.stderr
    p = shipsim_run(tmp_path, "scenario9")
    assert p.returncode == 2 and "no such scenario" in p.stderr


def test_realtime_run_is_paced_by_the_wall_clock(tmp_path):
    p = shipsim_run(tmp_path, "scenario1", "--mode", "realtime", "--max-time", "4", "--run-id", "rt")
    assert p.returncode == 1, p.stderr  # a timeout by --max-time
    s = json.loads((tmp_path / "rt" / "summary.json").read_text())
    assert s["mode"] == "realtime" and s["outcome"] == "timeout" and s["contacts"] == 0
    assert 3.5 <= s["sim_time_s"] <= 5.0 and 0.7 < s["real_time_factor"] < 1.3


def test_sigint_stops_the_whole_stack_cleanly(tmp_path):
    import os
    import signal

    with lockstep_stack(tmp_path, "int") as (p, _):
        os.kill(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=30)
    assert p.returncode == 130 and "interrupted" in err
    assert not orphans(tmp_path / "int"), "no orphan"


@pytest.mark.parametrize("victim", ["lidar", "autonomy"])
def test_a_service_killed_in_lockstep_ends_the_run_with_exit_3_naming_it(tmp_path, victim):
    import os
    import signal

    with lockstep_stack(tmp_path, "kill", "--no-rrd") as (p, pid_of):
        os.kill(pid_of(victim), signal.SIGKILL)
        _, err = p.communicate(timeout=60)
    assert p.returncode == 3, err
    assert f"{victim} exited with status -9" in err
    assert json.loads((tmp_path / "kill" / "summary.json").read_text())["outcome"] == "error"
    assert not orphans(tmp_path / "kill"), "no orphan"


def test_run_serve_shows_the_live_view_on_loopback_and_keeps_it_until_ctrl_c(tmp_path):
    import os
    import re
    import signal
    import urllib.request

    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--max-time",
            "3",
            "--serve",
            "--out",
            str(tmp_path),
            "--run-id",
            "srv",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    lines = []
    try:
        while not any("stays served" in line for line in lines):
            line = p.stderr.readline()
            assert line, "".join(lines)
            lines.append(line)
        url = next(m.group(1) for line in lines if (m := re.search(r"live view at (http://127\.0\.0\.1:\d+/)", line)))
        with urllib.request.urlopen(url, timeout=10) as r:  # still served after the run
            assert r.status == 200
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 1, err  # the run's own outcome (a timeout by --max-time), not 130
    assert (tmp_path / "srv" / "srv.rrd").stat().st_size > 0
    assert not orphans(tmp_path / "srv"), "no orphan"


def test_an_outside_scan_publisher_replaces_the_lidar_in_realtime(tmp_path):
    """The example sensor imports nothing from shipsim: only zenoh, msgpack and the schemas."""
    from pathlib import Path

    from shipsim.deploy.launcher import free_port
    from shipsim.common.mcapfile import read

    example = Path(__file__).parents[1] / "examples" / "scan_publisher.py"
    assert "shipsim" not in "".join(
        line for line in example.read_text().splitlines() if line.startswith(("import", "from"))
    )
    port = free_port()
    ext = subprocess.Popen(
        [
            sys.executable,
            str(example),
            "--run",
            "ext",
            "--vessel",
            "own",
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--buoy",
            "20,0.8,2.5",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        p = shipsim_run(
            tmp_path,
            "scenario1",
            "--mode",
            "realtime",
            "--without",
            "lidar",
            "--max-time",
            "6",
            "--router-port",
            str(port),
            "--run-id",
            "ext",
        )
    finally:
        ext.terminate()
        ext.wait(timeout=10)
    assert p.returncode == 1, p.stderr
    assert "lidar" not in json.loads((tmp_path / "ext" / "services.json").read_text())
    from shipsim.common import codec

    scans = [codec.decode(m.data) for m in read(tmp_path / "ext" / "recording.mcap") if m.topic.endswith("/scan")]
    guidance = [
        codec.decode(m.data) for m in read(tmp_path / "ext" / "recording.mcap") if m.topic.endswith("/guidance")
    ]
    assert len(scans) > 20 and all(s.ranges.dtype.str == "<f4" for s in scans)
    assert any(np.isfinite(s.ranges).any() for s in scans)  # it sees its buoy
    assert guidance and guidance[-1].mode in ("goal", "avoid")  # the autonomy steers by it: not stale


def test_a_supervisor_killed_with_sigkill_leaves_no_service_running(tmp_path):
    import os
    import signal
    import time

    from conftest import wait_until

    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--mode",
            "realtime",
            "--no-rrd",
            "--out",
            str(tmp_path),
            "--run-id",
            "k9",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    services = tmp_path / "k9" / "services.json"
    try:
        assert wait_until(lambda: services.exists() and "autonomy" in services.read_text(), 60.0)
        time.sleep(2.0)
        pids = [r["pid"] for r in json.loads(services.read_text()).values()]
        os.kill(p.pid, signal.SIGKILL)  # no chance to stop anything
        p.wait(timeout=10)
        assert wait_until(lambda: not [pid for pid in pids if pid_alive(pid)], 15.0), "services outlived it"
    finally:
        for pid in json.loads(services.read_text()).values() if services.exists() else []:
            try:
                os.killpg(pid["pid"], signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
