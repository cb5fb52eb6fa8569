"""The dynamics service through real processes: lockstep order, realtime failsafe, several vessels."""

from __future__ import annotations

import math
import queue
import sys
import time

import pytest

from conftest import wait_until
from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import ActuatorCommand, Health, RudderShaft, TwinShaft, VesselState
from shipsim.common.zenoh_config import BusConfig
from shipsim.services.dynamics.vessel import Vessel, load_params

pytestmark = pytest.mark.integration


def _dynamics(run, router, *args):
    return [sys.executable, "-m", "shipsim.services.dynamics", "--run", run, "--connect", router, *args]


def _clock(run, router, steps, *participants):
    argv = [
        sys.executable,
        "-m",
        "shipsim.services.clock",
        "--run",
        run,
        "--connect",
        router,
        "--steps",
        str(steps),
        "--step-timeout",
        "10",
    ]
    for p in participants:
        argv += ["--participant", p]
    return argv


def _otter_cmd(k):
    return {"shaft_speed_port": 90.0, "shaft_speed_starboard": 90.0 - 40.0 * math.sin(0.05 * k)}


def _onrt_cmd(k):
    return {"rudder_angle": math.radians(20.0) * (1 if (k // 50) % 2 == 0 else -1), "shaft_speed": 56.34}


def test_lockstep_applies_cmd_k_over_step_k_exactly_like_the_model(router, procs):
    """A pilot answers every state_k with cmd_k; the service's states must equal the model
    run alone with the same commands: same order, same numbers, no step lost or doubled."""
    steps = 150
    states: dict[str, list[VesselState]] = {"o1": [], "n1": []}
    with Bus("pilot", "dyn1", BusConfig(connect=[router])) as pilot:
        pubs = {vid: pilot.publisher(keys.cmd("dyn1", vid), ActuatorCommand) for vid in states}
        inbox: queue.Queue = queue.Queue()
        for vid in states:
            pilot.subscribe(keys.state("dyn1", vid), VesselState, lambda k, m: inbox.put(m))
        procs(_dynamics("dyn1", router, "--vessel", "o1:otter", "--vessel", "n1:onrt:0,0,0,1.146"))
        clock = procs(_clock("dyn1", router, steps, "dynamics"), text=True)
        deadline = time.monotonic() + 120
        while sum(map(len, states.values())) < 2 * steps and time.monotonic() < deadline and clock.poll() is None:
            try:
                msg = inbox.get(timeout=1.0)
            except queue.Empty:
                continue
            if states[msg.vessel_id] and states[msg.vessel_id][-1].stamp == msg.stamp:
                continue  # state_k published again while waiting: answer once
            k = len(states[msg.vessel_id])
            states[msg.vessel_id].append(msg)
            values = _otter_cmd(k) if msg.vessel_id == "o1" else _onrt_cmd(k)
            act = TwinShaft(**values) if msg.vessel_id == "o1" else RudderShaft(**values)
            pubs[msg.vessel_id].put(ActuatorCommand(stamp=msg.stamp, seq=k, vessel_id=msg.vessel_id, actuators=act))
        clock.wait(timeout=60)
        assert clock.returncode == 0, clock.stderr.read()
    for vid, kind, cmd in (("o1", "otter", _otter_cmd), ("n1", "onrt", _onrt_cmd)):
        got = states[vid]
        assert [m.stamp for m in got] == pytest.approx([0.1 * k for k in range(steps)])
        assert [m.seq for m in got] == list(range(steps))
        model = Vessel(kind, load_params(kind))
        if kind == "onrt":
            model.set_state(u=1.146)
        for k, msg in enumerate(got):
            s = model.state()
            assert msg.x == s["x"] and msg.y == s["y"] and msg.u == s["u"] and msg.r == s["r"], (vid, k)
            assert msg.psi == pytest.approx(math.remainder(s["psi"], 2 * math.pi), abs=1e-12)
            model.command(cmd(k))
            model.step(0.1)
        assert got[-1].x > 5.0  # it really went somewhere


def test_realtime_failsafe_engages_without_commands_and_health_says_so(router, procs):
    with Bus("joystick", "dyn2", BusConfig(connect=[router])) as joy:
        latest: list[VesselState] = []
        joy.subscribe(keys.state("dyn2", "o1"), VesselState, lambda k, m: latest.append(m))
        procs(
            _dynamics(
                "dyn2", router, "--vessel", "o1:otter", "--mode", "realtime", "--rate", "20", "--cmd-timeout", "0.5"
            )
        )
        pub = joy.publisher(keys.cmd("dyn2", "o1"), ActuatorCommand)
        assert wait_until(lambda: len(latest) > 3, 30.0)

        def health():
            replies = joy.query(keys.health("dyn2", "dynamics"), Health, timeout=1.0)
            return replies[0] if replies else None

        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:  # drive at 10 Hz
            pub.put(
                ActuatorCommand(
                    stamp=0.0, vessel_id="o1", actuators=TwinShaft(shaft_speed_port=100.0, shaft_speed_starboard=100.0)
                )
            )
            time.sleep(0.1)
        h = health()
        assert h.state == "ok" and h.details["o1.failsafe"] is False
        driving = latest[-1].actuators.shaft_speed_port
        assert driving > 90.0 and latest[-1].u > 0.5
        stamps = [m.stamp for m in latest]
        assert stamps == sorted(stamps) and stamps[-1] > 2.0  # simulation time follows the wall clock
        # stop commanding: within the timeout (+ lag) the propellers wind down
        assert wait_until(lambda: (h := health()) is not None and h.details["o1.failsafe"] is True, 3.0)
        assert health().state == "failsafe"
        assert wait_until(lambda: latest[-1].actuators.shaft_speed_port < 1.0, 3.0)
        # and commands again release it
        for _ in range(5):
            pub.put(
                ActuatorCommand(
                    stamp=0.0, vessel_id="o1", actuators=TwinShaft(shaft_speed_port=50.0, shaft_speed_starboard=50.0)
                )
            )
            time.sleep(0.05)
        assert wait_until(lambda: health().state == "ok", 3.0)


def test_commands_of_the_wrong_kind_or_vessel_are_rejected_and_counted(router, procs):
    with Bus("stray", "dyn3", BusConfig(connect=[router])) as stray:
        procs(_dynamics("dyn3", router, "--vessel", "o1:otter", "--mode", "realtime"))
        pub = stray.publisher(keys.cmd("dyn3", "o1"), ActuatorCommand)
        assert wait_until(lambda: bool(stray.query(keys.health("dyn3", "dynamics"), Health, timeout=1.0)), 30.0)
        bad = [
            ActuatorCommand(stamp=0.0, vessel_id="o1", actuators=RudderShaft(rudder_angle=0.1, shaft_speed=50.0)),
            ActuatorCommand(
                stamp=0.0, vessel_id="zz", actuators=TwinShaft(shaft_speed_port=1.0, shaft_speed_starboard=1.0)
            ),
        ]
        for _ in range(10):
            for m in bad:
                pub.put(m)
        assert wait_until(lambda: stray.query(keys.health("dyn3", "dynamics"), Health)[0].rejected == 20, 5.0)
        h = stray.query(keys.health("dyn3", "dynamics"), Health)[0]
        assert "twin_shaft" in h.last_error or "vessel" in h.last_error


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--vessel", "o1:boat"], "kind must be"),
        (["--vessel", "o/1:otter"], "vessel id"),
        (["--vessel", "o1:otter:1,2"], "pose"),
        (["--vessel", "o1:otter", "--vessel", "o1:onrt"], "unique"),
        (["--vessel", "o1:otter", "--set", "o1:nope=1"], "unknown parameter"),
        (["--vessel", "o1:otter", "--params", "o2=x.toml"], "--params"),
    ],
)
def test_bad_command_lines_exit_2(args, fragment):
    import subprocess

    p = subprocess.run(
        [sys.executable, "-m", "shipsim.services.dynamics", "--run", "r", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and fragment in p.stderr and "Traceback" not in p.stderr


def test_a_cold_kernel_cache_does_not_cost_the_first_lockstep_step(router, procs, tmp_path):
    """The first compile of the kernels takes seconds: the service does it before it
    announces itself, so step 0 is as quick as any other."""
    procs(
        _dynamics("dyn4", router, "--vessel", "o1:otter", "--no-await", "o1"),
        env={"NUMBA_CACHE_DIR": str(tmp_path / "cold-cache")},
    )
    argv = _clock("dyn4", router, 20, "dynamics")
    argv[argv.index("--step-timeout") + 1] = "2"
    argv += ["--start-timeout", "90"]
    clock = procs(argv, text=True)
    clock.wait(timeout=120)
    assert clock.returncode == 0, clock.stderr.read()
