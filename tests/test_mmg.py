"""MMG ships: KVLCC2 against the peer implementation shipmmg, ONRT physics (4-DOF, roll)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shipsim.services.dynamics import maneuvers, mmg
from shipsim.services.dynamics.vessel import Vessel, load_params

shipmmg = pytest.importorskip("shipmmg", reason="the peer implementation is a test extra")
from benchmarks.peer_shipmmg import run_peer  # noqa: E402

# The two places where shipmmg's formulation departs from the MMG standard method
# (Yasukawa & Yoshimura 2015), so that the same formulation can be compared:
# its wake fraction is w_P0 exp(-4 beta_P^2), and its speed and drift angle use v - x_G r.
SAME_FORMULATION = {"wake_model": "exponential", "x_g": 0.0}


def _kvlcc2(**over):
    v = Vessel("kvlcc2", load_params("kvlcc2", overrides=over))
    return v, maneuvers.approach(v)


def _rel(a, b):
    return abs(a - b) / abs(b)


@pytest.mark.parametrize("over, tol", [(SAME_FORMULATION, 0.005), ({"wake_model": "exponential"}, 0.02)])
def test_kvlcc2_turning_circle_agrees_with_shipmmg(over, tol):
    v, u0 = _kvlcc2(**over)
    ours = maneuvers.turning_circle(v, 35.0, 300.0, 0.1)
    peer = run_peer(v.parameters.values, u0, ours)
    a, b = maneuvers.turning_metrics(ours, 7.0), maneuvers.turning_metrics(peer, 7.0)
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_turning_radius_m", "speed_loss"):
        assert _rel(a[key], b[key]) < tol, (key, a[key], b[key])


def test_kvlcc2_zigzag_agrees_with_shipmmg_in_the_same_formulation():
    v, u0 = _kvlcc2(**SAME_FORMULATION)
    ours, executes = maneuvers.zigzag(v, 20.0, 20.0, 150.0, 0.1)
    peer = run_peer(v.parameters.values, u0, ours)
    a = maneuvers.zigzag_metrics(ours, executes, 20.0, 7.0, u0)
    b = maneuvers.zigzag_metrics(peer, executes, 20.0, 7.0, u0)
    for key in ("first_overshoot_deg", "second_overshoot_deg"):
        assert _rel(a[key], b[key]) < 0.005, (key, a[key], b[key])
    assert np.degrees(np.max(np.abs(ours["psi"] - peer["psi"]))) < 0.1


def test_kvlcc2_standard_method_differs_from_shipmmg_only_by_its_two_departures():
    """With the standard wake model and x_G = 0.25 m the metrics move by a few per cent
    (docs/models.md, "KVLCC2 against shipmmg"); switching just those two back closes the gap."""
    v, u0 = _kvlcc2()
    ours, executes = maneuvers.zigzag(v, 20.0, 20.0, 150.0, 0.1)
    peer = run_peer(v.parameters.values, u0, ours)
    a = maneuvers.zigzag_metrics(ours, executes, 20.0, 7.0, u0)
    b = maneuvers.zigzag_metrics(peer, executes, 20.0, 7.0, u0)
    assert 0.02 < _rel(a["first_overshoot_deg"], b["first_overshoot_deg"]) < 0.25


def test_kvlcc2_straight_run_keeps_the_straight_wake():
    """The wake change with drift must vanish in a straight run (a known pitfall)."""
    p = load_params("kvlcc2").values
    v, u0 = _kvlcc2()
    v.step(60.0)
    s = v.state()
    assert s["u"] == pytest.approx(u0, rel=1e-6) and s["v"] == 0.0 and s["r"] == 0.0
    assert u0 == pytest.approx(p.approach_speed, abs=0.005)


def test_kvlcc2_meets_the_imo_criteria():
    v, _ = _kvlcc2()
    m = maneuvers.turning_metrics(maneuvers.turning_circle(v, 35.0, 300.0, 0.1), 7.0)
    assert 2.5 < m["advance_L"] < 4.5 and 2.5 < m["tactical_diameter_L"] < 5.0


# --------------------------------------------------------------------------- ONRT


def _onrt(**over):
    v = Vessel("onrt", load_params("onrt", overrides=over))
    return v, maneuvers.approach(v)


def test_onrt_settles_near_its_approach_speed_at_538_rpm():
    v, u0 = _onrt()
    assert u0 == pytest.approx(1.146, abs=0.002)  # the provisional set; the paper gives 1.11
    v.x[6] = 0.8  # and it really gets there from slower
    v.step(120.0)
    assert v.state()["u"] == pytest.approx(u0, rel=1e-3)


def test_onrt_straight_run_has_no_sway_yaw_or_roll():
    v, _ = _onrt()
    v.step(60.0)
    s = v.state()
    assert s["v"] == 0.0 and s["r"] == 0.0 and s["phi"] == 0.0 and s["y"] == 0.0


def test_onrt_mirrored_rudder_gives_mirrored_trajectories():
    a, _ = _onrt()
    b, _ = _onrt()
    ta = maneuvers.turning_circle(a, 20.0, 60.0, 0.5)
    tb = maneuvers.turning_circle(b, -20.0, 60.0, 0.5)
    for key, sign in (("x", 1), ("y", -1), ("psi", -1), ("phi", -1), ("u", 1), ("v", -1), ("r", -1)):
        np.testing.assert_allclose(ta[key], sign * tb[key], atol=1e-9)
    assert ta["r"][-1] > 0  # positive rudder turns to starboard


def test_onrt_zero_input_decays_to_rest():
    """Engines stopped, rudder amidships: sway, yaw and roll die out, and the surge speed
    follows the pure quadratic resistance law u(t) = u0 / (1 + k u0 t)."""
    p = load_params("onrt").values
    v, u0 = _onrt()
    v.command({"rudder_angle": 0.0, "shaft_speed": 0.0})
    v.set_state(v=0.05, r=0.05, phi=0.05)
    v.step(120.0)
    s = v.state()
    assert max(abs(s[k]) for k in ("v", "r", "p", "phi")) < 1e-3
    mass_x = p.mass + p.m_x * 0.5 * p.rho * p.length**2 * p.draft
    k = p.r_0 * 0.5 * p.rho * p.length * p.draft / mass_x
    v.step(480.0)
    u_600 = v.state()["u"]
    v2, _ = _onrt()
    v2.command({"rudder_angle": 0.0, "shaft_speed": 0.0})
    v2.step(600.0)
    assert v2.state()["u"] == pytest.approx(u0 / (1 + k * u0 * 600.0), rel=1e-3)
    assert 0 < u_600 < 0.05


def test_onrt_heels_into_the_turn_first_then_outward():
    v, _ = _onrt()
    traj = maneuvers.turning_circle(v, 35.0, 60.0, 0.02)
    phi = traj["phi"]
    assert phi[: int(3 / 0.02)].max() > 1e-3  # first seconds: heel to starboard, into the turn
    assert phi[-200:].mean() < -5e-3  # steady turn: heel to port, outward
    assert traj["r"][-1] > 0


def test_onrt_roll_decays_with_the_models_damping():
    p = load_params("onrt").values
    v, u0 = _onrt()
    v.set_state(phi=math.radians(5.0))
    traj = maneuvers.run_schedule(v, [(0.0, {"rudder_angle": 0.0, "shaft_speed": p.approach_shaft_speed})], 10.0, 0.02)
    phi = traj["phi"]
    peaks = [i for i in range(1, len(phi) - 1) if phi[i] > phi[i - 1] and phi[i] >= phi[i + 1] and phi[i] > 0]
    assert len(peaks) >= 2
    ratio = phi[peaks[1]] / phi[peaks[0]]
    # Linear roll: (I_xx + J_xx) p_dot = K_p p - m g GM phi  =>  zeta from the model's numbers.
    c = mmg.constants(p)
    i_x = c[mmg._IX]
    k_p = -0.5 * p.rho * p.length * p.draft * p.k_p * u0 * p.length**2
    stiffness = p.mass * p.g * p.gm
    zeta = k_p / (2 * math.sqrt(stiffness * i_x))
    expected = math.exp(-2 * math.pi * zeta / math.sqrt(1 - zeta**2))
    assert 0.2 < zeta < 0.5
    assert ratio == pytest.approx(expected, rel=0.05)


def test_onrt_parameter_reading_is_course_stable_and_documented():
    ps = load_params("onrt")
    assert mmg.straight_line_stability(ps.values) > 0
    assert "y_r" in ps.assumed and "k_p" in ps.assumed


def test_rudder_servo_rate_and_limit():
    v, _ = _onrt()
    v.command({"rudder_angle": math.radians(90), "shaft_speed": 56.34})
    assert v.saturated == 1
    v.step(0.5)
    assert math.degrees(v.state()["rudder_angle"]) == pytest.approx(17.5, abs=1e-9)  # 35 deg/s
    v.step(2.0)
    assert math.degrees(v.state()["rudder_angle"]) == pytest.approx(35.0, abs=1e-9)  # the limit


def test_onrt_steady_turn_is_steady_with_no_heave_or_pitch():
    v, _ = _onrt()
    traj = maneuvers.turning_circle(v, 35.0, 200.0, 0.5)
    assert np.all(traj["z"] == 0.0) and np.all(traj["theta"] == 0.0)
    late = traj.data[-100:]
    for name in ("u", "v", "r", "phi"):
        col = late[:, traj.columns.index(name)]
        assert np.ptp(col) < 1e-6 * max(1.0, abs(col).max()), name
    assert abs(traj["p"][-1]) < 1e-8
