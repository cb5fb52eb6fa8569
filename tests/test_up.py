"""Launch files, `shipsim up` / `shipsim status`, restarts on crash with backoff."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest
from pathlib import Path

from conftest import pid_alive, running_stack, wait_until
from shipsim.deploy import launchfile
from shipsim.deploy.launcher import Keeper, Launcher, ProcessSpec, RestartPolicy, free_port


def test_a_crashing_process_is_restarted_fast_then_with_backoff_then_given_up(tmp_path):
    policy = RestartPolicy(first_delay=0.1, factor=2.0, max_delay=10.0, limit=3)
    events, pids, times = [], [], []
    with Launcher(tmp_path) as lx:
        lx.start(ProcessSpec("crasher", [sys.executable, "-c", "import sys; sys.exit(1)"]))
        keeper = Keeper(lx, policy, ["crasher"], on_event=events.append)
        t0 = time.monotonic()
        while not keeper.failed and time.monotonic() - t0 < 20:
            keeper.poll()
            pid = json.loads((tmp_path / "services.json").read_text())["crasher"]["pid"]
            if not pids or pid != pids[-1]:
                pids.append(pid)
                times.append(time.monotonic() - t0)
            time.sleep(0.01)
    assert keeper.failed == {"crasher"} and keeper.restarts["crasher"] == 3
    assert len(set(pids)) == 4  # the first start and three restarts, each in services.json
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert gaps[0] < 0.5  # the first restart comes within 0.5 s
    assert gaps[1] > gaps[0] and gaps[2] > gaps[1]  # then backs off
    assert "restart limit (3) reached" in events[-1]


def test_a_process_that_stays_up_is_not_restarted(tmp_path):
    with Launcher(tmp_path) as lx:
        lx.start(ProcessSpec("sleeper", [sys.executable, "-c", "import time; time.sleep(30)"]))
        keeper = Keeper(lx, RestartPolicy(), ["sleeper"])
        for _ in range(20):
            assert not keeper.poll()
            time.sleep(0.01)
        assert keeper.restarts["sleeper"] == 0


def _launch(tmp_path, port: int, extra: str = "") -> str:
    f = tmp_path / "stack.toml"
    f.write_text(f"""
run = "uptest"
out = "{tmp_path / "runs"}"
[router]
listen = "tcp/127.0.0.1:{port}"
[restart]
first_delay_s = 0.2
[[services]]
service = "world"
args = ["--scenario", "scenario1"]
[[services]]
service = "dynamics"
[[services]]
service = "lidar"
[[services]]
service = "autonomy"
vessels = ["own"]
{extra}
""")
    return str(f)


@pytest.mark.parametrize(
    "body, expected",
    [
        ("run = 'r'\n[[services]]\nservice = 'world'\ncolour = 'red'\n", "services.0.colour: unknown field"),
        ("run = 'r'\n[[services]]\nservice = 'autonomy'\n", "names the vessels it pilots"),
        ("run = 'r'\n[[services]]\nservice = 'lidar'\n[[services]]\nservice = 'lidar'\n", "unique"),
        ("run = 'bad id!'\n[[services]]\nservice = 'world'\n", "run:"),
        ("run = 'r'\n[restart]\nfirst_delay_s = 2.0\n[[services]]\nservice = 'world'\n", "restart.first_delay_s"),
        ("run = 'r'\nservices = []\n", "services:"),
        ("run = 'r'\n[[services]]\ncommand = ['true']\n", "needs a `name`"),
        ("run = 'r'\n[[services]]\nservice = 'viewer'\nprocess = 'p'\n", "composes shipsim services"),
        ("run = 'r'\n[[services]]\nservice = 'lidar'\nprocess = 'p'\nhost = 'boat'\n", "for local entries"),
        (
            "run = 'r'\n[[services]]\nservice = 'lidar'\nprocess = 'p'\n[[services]]\nservice = 'lidar'\nname = 'l2'\n"
            "process = 'p'\n",
            "holds lidar twice",
        ),
    ],
)
def test_a_bad_launch_file_is_exit_2_with_one_line_per_problem(tmp_path, body, expected):
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(launchfile.LaunchError) as err:
        launchfile.load(f)
    assert any(expected in line and line.startswith(str(f)) for line in err.value.problems), err.value.problems
    p = subprocess.run([sys.executable, "-m", "shipsim", "up", str(f)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and expected in p.stderr and "Traceback" not in p.stderr


def test_shipped_launch_files_are_valid():
    from pathlib import Path

    files = sorted((Path(launchfile.__file__).parent / "launch").glob("*.toml"))
    assert len(files) >= 2
    for f in files:
        launchfile.load(f)


@pytest.mark.integration
def test_up_runs_the_stack_restarts_a_killed_service_and_stops_clean_on_sigint(tmp_path):
    port = free_port()
    remote = '[[services]]\nservice = "recorder"\nname = "logger"\nhost = "elsewhere"\n'
    p = subprocess.Popen(
        [sys.executable, "-m", "shipsim", "up", _launch(tmp_path, port, remote)],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    lines: list[str] = []
    try:
        while not any("waiting for logger on elsewhere" in line for line in lines):  # after "alive"
            line = p.stderr.readline()
            assert line, "shipsim up ended early:\n" + "".join(lines)
            lines.append(line)
        assert any("local services alive" in line for line in lines)
        table_file = tmp_path / "runs" / "uptest" / "services.json"
        table = json.loads(table_file.read_text())
        assert {"router", "world", "dynamics", "lidar", "autonomy"} == set(table)
        st = subprocess.run(
            [
                sys.executable,
                "-m",
                "shipsim",
                "status",
                "--connect",
                f"tcp/127.0.0.1:{port}",
                "--run",
                "uptest",
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert st.returncode == 0, st.stderr
        alive = {r["service"]: r for r in json.loads(st.stdout)}
        assert {"router", "world", "dynamics", "lidar", "autonomy"} <= set(alive)
        assert alive["lidar"]["pid"] == table["lidar"]["pid"]
        old = table["lidar"]["pid"]
        t_kill = time.monotonic()
        os.kill(old, signal.SIGKILL)
        assert wait_until(lambda: json.loads(table_file.read_text())["lidar"]["pid"] != old, 10.0)
        assert time.monotonic() - t_kill < 3.0  # restarted at once (first delay 0.2 s)
        while not any("lidar is alive" in line for line in lines[-3:]):
            lines.append(p.stderr.readline())
        pids = [r["pid"] for r in json.loads(table_file.read_text()).values()]
    finally:
        os.killpg(p.pid, signal.SIGINT)
        rest = p.communicate(timeout=60)[1]
    assert p.returncode == 0, rest
    assert "stopped" in rest
    assert not [pid for pid in pids if pid_alive(pid)], "no process left behind"
    nobody = subprocess.run(
        [sys.executable, "-m", "shipsim", "status", "--connect", f"tcp/127.0.0.1:{port}", "--timeout", "0.5"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert nobody.returncode == 1 and "nothing answered" in nobody.stderr


@pytest.mark.integration
def test_up_composes_the_entries_of_one_process_and_restarts_it_whole(tmp_path):
    """``process = "sim"``: world, dynamics and LiDAR in one process, the autonomy apart; each
    service still has its own health and liveliness, the vessel gets under way, and a killed
    composed process comes back with all of its services."""
    from shipsim.common import keys
    from shipsim.common.bus import Bus
    from shipsim.common.messages import VesselState
    from shipsim.common.zenoh_config import BusConfig

    port = free_port()
    f = _launch(tmp_path, port)
    text = Path(f).read_text()
    for name in ("world", "dynamics", "lidar"):
        text = text.replace(f'service = "{name}"', f'service = "{name}"\nprocess = "sim"')
    Path(f).write_text(text)
    p = subprocess.Popen(
        [sys.executable, "-m", "shipsim", "up", f], stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        lines: list[str] = []
        while not any("local services alive" in line for line in lines):
            line = p.stderr.readline()
            assert line, "shipsim up ended early:\n" + "".join(lines)
            lines.append(line)
        table_file = tmp_path / "runs" / "uptest" / "services.json"
        table = json.loads(table_file.read_text())
        assert {"router", "sim", "autonomy"} == set(table)
        st = subprocess.run(
            [
                sys.executable,
                "-m",
                "shipsim",
                "status",
                "--connect",
                f"tcp/127.0.0.1:{port}",
                "--run",
                "uptest",
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        alive = {r["service"]: r for r in json.loads(st.stdout)}
        assert {"world", "dynamics", "lidar", "autonomy"} <= set(alive)
        assert alive["world"]["pid"] == alive["lidar"]["pid"] == table["sim"]["pid"] != alive["autonomy"]["pid"]
        with Bus("probe", "uptest", BusConfig(connect=[f"tcp/127.0.0.1:{port}"])) as probe:
            states = []
            probe.subscribe(keys.state("uptest", "own"), VesselState, lambda k, m: states.append(m))
            assert wait_until(lambda: states and states[-1].u > 0.5, 30.0)  # under way, piloted from outside
            old = table["sim"]["pid"]
            os.kill(old, signal.SIGKILL)
            assert wait_until(lambda: json.loads(table_file.read_text())["sim"]["pid"] != old, 10.0)
            n = len(states)
            assert wait_until(lambda: len(states) > n + 10, 30.0)  # the restarted simulator goes on
    finally:
        os.killpg(p.pid, signal.SIGINT)
        rest = p.communicate(timeout=60)[1]
    assert p.returncode == 0, rest


@pytest.mark.integration
def test_a_realtime_run_restarts_a_killed_lidar_and_goes_on(tmp_path):
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--mode",
            "realtime",
            "--max-time",
            "6",
            "--no-rrd",
            "--out",
            str(tmp_path),
            "--run-id",
            "rt",
        ],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        table = tmp_path / "rt" / "services.json"
        assert wait_until(lambda: table.exists() and "lidar" in json.loads(table.read_text()), 60.0)
        lines = []
        while not any(line.startswith("t = ") and "own:" in line for line in lines):
            line = p.stderr.readline()
            assert line, "".join(lines)
            lines.append(line)
        os.kill(json.loads(table.read_text())["lidar"]["pid"], signal.SIGKILL)
        err = p.communicate(timeout=120)[1]
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 1, err  # the time limit, not an infrastructure failure
    assert "lidar restarted (restart 1 of 5" in err
    assert json.loads((tmp_path / "rt" / "summary.json").read_text())["outcome"] == "timeout"
    from shipsim.common import codec
    from shipsim.common.mcapfile import read

    seqs = {}
    for m in read(tmp_path / "rt" / "recording.mcap"):
        for topic in ("state", "guidance", "clearance"):  # the publishers that survived
            if m.topic.endswith(f"vessel/own/{topic}"):
                seqs.setdefault(topic, []).append(codec.decode(m.data).seq)
    for topic, s in seqs.items():
        assert s == list(range(s[0], s[0] + len(s))), f"a gap in the recorded {topic} stream"


@pytest.mark.integration
def test_a_killed_router_is_restarted_and_the_realtime_run_resumes(tmp_path):
    from shipsim.common import keys
    from shipsim.common.bus import Bus
    from shipsim.common.messages import VesselState
    from shipsim.common.zenoh_config import BusConfig

    table = tmp_path / "rr" / "services.json"
    states: list[VesselState] = []
    with running_stack(tmp_path, "rr", "scenario1", "--mode", "realtime", "--max-time", "20", "--no-rrd") as (
        p,
        router,
    ):
        with Bus("probe", "rr", BusConfig(connect=[router])) as bus:
            bus.subscribe(keys.state("rr", "own"), VesselState, lambda k, m: states.append(m))
            assert wait_until(lambda: len(states) > 20, 60.0)
            old = json.loads(table.read_text())["router"]["pid"]
            os.kill(old, signal.SIGKILL)
            time.sleep(0.3)
            n = len(states)
            assert wait_until(lambda: json.loads(table.read_text())["router"]["pid"] != old, 5.0)
            assert wait_until(lambda: len(states) > n + 10, 20.0), "states flow again through the new router"
        if p.poll() is None:  # no need to wait for its time limit
            p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    assert p.returncode in (1, 130), err  # the run went on: to its time limit, or until we stopped it
    assert "router restarted" in err


def test_a_router_port_taken_by_another_process_is_told_apart(tmp_path, monkeypatch):
    import socket

    from shipsim.deploy import launcher as launcher_module

    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    ports = iter([taken.getsockname()[1], free_port()])
    monkeypatch.setattr(launcher_module, "free_port", lambda host="127.0.0.1": next(ports))
    try:
        with Launcher(tmp_path) as lx:
            endpoint = launcher_module.start_router(lx, "race")  # the first port answers, but not for a router
            assert endpoint and not endpoint.endswith(f":{taken.getsockname()[1]}")
            table = json.loads((tmp_path / "services.json").read_text())
            assert set(table) == {"router"} and table["router"]["pid"] == lx.procs["router"].pid
        f = tmp_path / "taken.toml"
        f.write_text(
            f'run = "t"\nout = "{tmp_path}"\n[router]\nlisten = "tcp/127.0.0.1:{taken.getsockname()[1]}"\n'
            '[[services]]\nservice = "world"\nargs = ["--scenario", "scenario1"]\n'
        )
        p = subprocess.run([sys.executable, "-m", "shipsim", "up", str(f)], capture_output=True, text=True, timeout=60)
        assert p.returncode == 3 and "the router did not start" in p.stderr
    finally:
        taken.close()


@pytest.mark.integration
def test_a_restarted_dynamics_resumes_from_the_last_state_and_the_failsafe_holds_while_autonomy_is_down(tmp_path):
    from shipsim.common import keys
    from shipsim.common.bus import Bus
    from shipsim.common.messages import VesselState
    from shipsim.common.zenoh_config import BusConfig

    table = tmp_path / "res" / "services.json"
    states: list[VesselState] = []
    with running_stack(tmp_path, "res", "scenario1", "--mode", "realtime", "--max-time", "30", "--no-rrd") as (
        p,
        router,
    ):
        with Bus("probe", "res", BusConfig(connect=[router])) as bus:
            bus.subscribe(keys.state("res", "own"), VesselState, lambda k, m: states.append(m))
            assert wait_until(lambda: states and states[-1].x > 8.0, 60.0), "the vessel got under way"
            before = states[-1]
            os.kill(json.loads(table.read_text())["dynamics"]["pid"], signal.SIGKILL)
            n = len(states)
            assert wait_until(lambda: len(states) > n + 5, 20.0), "states again after the restart"
            resumed = states[n]
            assert abs(resumed.x - before.x) < 3.0 and resumed.x > 5.0, (before.x, resumed.x)  # not the start
            assert resumed.stamp >= before.stamp  # time goes on
            os.kill(json.loads(table.read_text())["autonomy"]["pid"], signal.SIGSTOP)  # the command stream stops
            assert wait_until(lambda: states[-1].actuators.shaft_speed == 0.0, 10.0), "failsafe: propellers stopped"
            os.kill(json.loads(table.read_text())["autonomy"]["pid"], signal.SIGCONT)
        if p.poll() is None:  # no need to wait for its time limit
            p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    assert p.returncode in (1, 130), err  # the run went on: to its time limit, or until we stopped it
    assert "dynamics restarted" in err


def test_a_restarted_autonomy_goes_on_from_the_waypoint_it_had_reached(tmp_path):
    from shipsim.common import keys
    from shipsim.common.bus import Bus
    from shipsim.common.messages import Guidance, VesselState
    from shipsim.common.zenoh_config import BusConfig

    f = tmp_path / "legs.toml"
    f.write_text("""
name = "legs"
time_limit = 120
[[vessels]]
id = "own"
kind = "otter"
start = [0, 0]
[vessels.mission]
waypoints = [[6, 0], [60, 40]]
goal = [60, -40]
acceptance_radius = 2.0
""")
    table = tmp_path / "legs" / "services.json"
    guidance: list[Guidance] = []
    states: list[VesselState] = []
    with running_stack(tmp_path, "legs", str(f), "--mode", "realtime", "--max-time", "40", "--no-rrd") as (p, router):
        with Bus("probe", "legs", BusConfig(connect=[router])) as bus:
            bus.subscribe(keys.guidance("legs", "own"), Guidance, lambda k, m: guidance.append(m))
            bus.subscribe(keys.state("legs", "own"), VesselState, lambda k, m: states.append(m))
            # past the first waypoint and well clear of it: a fresh pilot would turn back to it
            assert wait_until(
                lambda: (
                    guidance
                    and guidance[-1].active_waypoint == 1
                    and states
                    and math.dist((states[-1].x, states[-1].y), (6.0, 0.0)) > 6.0
                ),
                60.0,
            )
            os.kill(json.loads(table.read_text())["autonomy"]["pid"], signal.SIGKILL)
            n = len(guidance)
            assert wait_until(lambda: any(g.seq == 0 for g in guidance[n:]), 30.0), "guidance again after the restart"
            first = next(g for g in guidance[n:] if g.seq == 0)  # the restarted pilot's first decision
            assert first.active_waypoint == 1, first
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    assert "autonomy restarted" in err


def test_a_command_entry_is_ready_when_running_and_one_that_may_not_restart_stops_the_stack(tmp_path):
    port = free_port()
    f = tmp_path / "cmd.toml"
    f.write_text(f"""
run = "cmd"
out = "{tmp_path / "runs"}"
[router]
listen = "tcp/127.0.0.1:{port}"
[[services]]
command = ["{sys.executable}", "-c", "import time; time.sleep(1.5)"]
name = "short"
restart = false
""")
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "shipsim", "up", str(f)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 3, p.stderr
    assert "local services alive" in p.stderr  # ready without a liveliness token
    assert "short failed for good" in p.stderr and time.monotonic() - t0 < 30


def test_a_restarted_writer_never_truncates_what_the_first_one_wrote(tmp_path):
    from shipsim.common.service import unused_path

    f = tmp_path / "recording.mcap"
    assert unused_path(f) == f
    f.write_bytes(b"first")
    assert unused_path(f) == tmp_path / "recording.1.mcap"
    (tmp_path / "recording.1.mcap").write_bytes(b"second")
    assert unused_path(f) == tmp_path / "recording.2.mcap"
