"""The autonomy's set-point mode (outside speed and yaw-rate set-points, no planner): the
controller alone, and its closed loop on each vessel model."""

from __future__ import annotations

import math

import pytest

from shipsim.services.autonomy import params as ap
from shipsim.services.autonomy import setpoint as spm
from shipsim.services.autonomy.component import Autonomy


@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_no_fresh_setpoint_stops_the_vessel(kind):
    pilot = spm.SetpointPilot(ap.load(kind), spm.load(kind))
    stopped = {k: 0.0 for k in pilot.step(0.0, 1.0, 0.0, 1.0, 0.0, 0.0)}
    assert pilot.step(0.1, 1.0, 0.0, None, None, 0.0) == stopped
    assert pilot.step(0.2, 1.0, 0.0, 1.0, 0.1, pilot.sp.timeout + 0.01) == stopped
    assert pilot.step(0.3, 1.0, 0.0, 1.0, 0.1, pilot.sp.timeout - 0.01) != stopped


def test_a_starboard_rate_setpoint_puts_the_rudder_to_starboard_at_the_cruise_point():
    p, sp = ap.load("onrt"), spm.load("onrt")
    pilot = spm.SetpointPilot(p, sp)
    cmd = pilot.step(0.0, p.cruise_speed, 0.0, p.cruise_speed, 0.1, 0.0)
    assert cmd["shaft_speed"] == pytest.approx(p.cruise_shaft_speed)  # the feed-forward at the cruise point
    assert cmd["rudder_angle"] > 0  # positive rudder turns to starboard (r > 0)
    assert pilot.step(0.1, p.cruise_speed, 0.0, p.cruise_speed, -0.1, 0.0)["rudder_angle"] < 0


def test_a_port_rate_setpoint_drives_the_starboard_propeller_harder_on_the_otter():
    p, sp = ap.load("otter"), spm.load("otter")
    cmd = spm.SetpointPilot(p, sp).step(0.0, 1.0, 0.0, 1.0, -0.2, 0.0)
    assert cmd["shaft_speed_starboard"] > cmd["shaft_speed_port"]  # a yaw moment to port (eq. 9)


def test_set_point_mode_is_realtime_only():
    with pytest.raises(ValueError, match="realtime"):
        Autonomy(["own"], "lockstep", setpoint=True)


@pytest.mark.parametrize("kind, rate", [("onrt", 0.05), ("otter", -0.1)])
def test_the_closed_loop_holds_the_speed_and_yaw_rate_setpoints(kind, rate):
    """The controller on the vessel model itself (the dynamics' kernel, 10 Hz control): after
    60 s at a set-point the vessel sails near that speed and turns at that rate."""
    from shipsim.services.dynamics import vessel as vm

    p, sp = ap.load(kind), spm.load(kind)
    pilot = spm.SetpointPilot(p, sp)
    v = vm.Vessel(kind, vm.load_params(kind))
    speed = 0.8 * p.cruise_speed
    v.set_state(u=speed)
    rs = []
    for k in range(600):
        s = v.state()
        v.command(pilot.step(0.1 * k, s["u"], s["r"], speed, rate, 0.0))
        v.step(0.1)
        rs.append(s["r"])
    s = v.state()
    assert s["u"] == pytest.approx(speed, rel=0.15), s["u"]
    assert sum(rs[-100:]) / 100 == pytest.approx(rate, abs=0.15 * abs(rate)), rs[-1]
    assert math.isfinite(s["psi"])
