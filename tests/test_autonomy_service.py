"""The autonomy service in realtime: stale scans hold then stop; no state, no command."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest

from conftest import wait_until
from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import ActuatorCommand, Guidance
from shipsim.common.zenoh_config import BusConfig

pytestmark = pytest.mark.integration


def _svc(module, run, router, *args):
    return [sys.executable, "-m", module, "--run", run, "--connect", router, *args]


def test_realtime_stale_scan_holds_then_stops_and_no_state_means_no_command(router, procs):
    run = "au1"
    rt = ["--mode", "realtime"]
    procs(_svc("shipsim.services.world", run, router, "--scenario", "scenario1", *rt))
    with Bus("observer", run, BusConfig(connect=[router])) as obs:
        guidance, cmds = [], []
        obs.subscribe(keys.guidance(run, "own"), Guidance, lambda k, m: guidance.append(m))
        obs.subscribe(keys.cmd(run, "own"), ActuatorCommand, lambda k, m: cmds.append(m))
        procs(_svc("shipsim.services.autonomy", run, router, "--vessel", "own", *rt))
        time.sleep(3.0)
        assert cmds == [] and guidance == []  # mission known, but no state: no command
        procs(_svc("shipsim.services.dynamics", run, router, "--from-world", *rt))
        lidar = procs(_svc("shipsim.services.lidar", run, router, *rt))
        assert wait_until(lambda: any(g.mode in ("goal", "avoid") for g in guidance), 60.0)
        assert cmds and cmds[-1].actuators.shaft_speed == pytest.approx(56.34)
        os.killpg(lidar.pid, signal.SIGSTOP)  # the sensor freezes
        t0 = time.monotonic()
        assert wait_until(lambda: guidance[-1].mode == "hold", 3.0)
        hold_after = time.monotonic() - t0
        # (command and guidance come on two subscriptions: the command may land a moment later)
        assert wait_until(lambda: cmds[-1].actuators.shaft_speed == pytest.approx(30.0), 0.5)  # minimum steerage
        assert wait_until(lambda: guidance[-1].mode == "stop", 5.0)
        stop_after = time.monotonic() - t0
        assert wait_until(lambda: cmds[-1].actuators.shaft_speed == 0.0 and cmds[-1].actuators.rudder_angle == 0.0, 0.5)
        assert hold_after < stop_after < 3.0
        os.killpg(lidar.pid, signal.SIGCONT)
        assert wait_until(lambda: guidance[-1].mode in ("goal", "avoid"), 5.0)  # and it recovers
