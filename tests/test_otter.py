"""Otter USV (Fossen 6-DOF): agreement with Fossen's own simulator, and physics that must hold."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from shipsim.services.dynamics.vessel import Vessel, load_params

DATA = Path(__file__).parent / "data" / "fossen_otter"
SCHEDULES = {
    "straight": ([(0.0, 100.0, 100.0)], 0.0, 0.0),
    "turn": ([(0.0, 100.0, 50.0)], 0.0, 0.0),
    "spin": ([(0.0, 80.0, -40.0)], 0.0, 0.0),
    "steps": ([(0.0, 90.0, 90.0), (20.0, 90.0, 30.0), (60.0, 60.0, 60.0), (80.0, -50.0, -50.0)], 0.0, 0.0),
    "current": ([(0.0, 90.0, 70.0)], 0.3, math.radians(30.0)),
}


def _reference(name):
    with open(DATA / f"{name}.csv") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return rows


def _simulate(name, method="euler", dt=0.02, **overrides):
    schedule, vc, beta = SCHEDULES[name]
    ps = load_params("otter", overrides={"payload_kg": 25, "current_speed": vc, "current_direction": beta, **overrides})
    v = Vessel("otter", ps, method=method, dt=dt)
    ref = _reference(name)
    out = [v.state()]
    t = 0.0
    for row in ref[1:]:
        target = row["t"]
        active = [s for s in schedule if s[0] <= target - 0.5 + 1e-9][-1]
        v.command({"shaft_speed_port": active[1], "shaft_speed_starboard": active[2]})
        v.step(round(target - t, 10))
        t = target
        out.append(v.state())
    return ref, out


def _path_length(rows):
    xy = np.array([[r["x"], r["y"]] for r in rows])
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


@pytest.mark.parametrize("name", sorted(SCHEDULES))
def test_agrees_with_fossens_simulator(name):
    """Acceptance: payload 25 kg, forward Euler at 0.02 s, from rest: within 3 % of
    the distance travelled and 3 degrees of heading, all along the run."""
    ref, ours = _simulate(name)
    travelled = _path_length(ref)
    pos_err = max(math.hypot(a["x"] - b["x"], a["y"] - b["y"]) for a, b in zip(ref, ours))
    psi_err = max(abs(a["psi"] - b["psi"]) for a, b in zip(ref, ours))
    assert pos_err <= 0.03 * travelled, (pos_err, travelled)
    assert math.degrees(psi_err) <= 3.0
    # In fact the model is the same model: it agrees to round-off.
    assert pos_err < 1e-6 * max(travelled, 1.0) and psi_err < 1e-8
    for key in ("z", "phi", "theta", "u", "v", "w", "p", "q", "r", "shaft_speed_port"):
        refkey = "n_port" if key == "shaft_speed_port" else key
        assert max(abs(a[refkey] - b[key]) for a, b in zip(ref, ours)) < 1e-6, key


def test_rk4_and_euler_agree_closely_at_small_steps():
    _, euler = _simulate("turn", method="euler", dt=0.005)
    _, rk4 = _simulate("turn", method="rk4", dt=0.02)
    assert abs(euler[-1]["psi"] - rk4[-1]["psi"]) < 0.02
    assert math.hypot(euler[-1]["x"] - rk4[-1]["x"], euler[-1]["y"] - rk4[-1]["y"]) < 0.1


def _otter(payload=10.0, method="rk4", **overrides):
    return Vessel("otter", load_params("otter", overrides={"payload_kg": payload, **overrides}), method=method)


def test_equal_thrust_goes_straight_without_sway_or_yaw():
    v = _otter()
    v.command({"shaft_speed_port": 80.0, "shaft_speed_starboard": 80.0})
    v.step(30.0)
    s = v.state()
    assert s["x"] > 30 and s["y"] == 0.0 and s["psi"] == 0.0 and s["v"] == 0.0 and s["r"] == 0.0


def test_mirrored_commands_give_mirrored_trajectories():
    a, b = _otter(), _otter()
    a.command({"shaft_speed_port": 90.0, "shaft_speed_starboard": 40.0})
    b.command({"shaft_speed_port": 40.0, "shaft_speed_starboard": 90.0})
    for _ in range(30):
        a.step(1.0)
        b.step(1.0)
        sa, sb = a.state(), b.state()
        assert sa["x"] == pytest.approx(sb["x"], abs=1e-9)
        assert sa["y"] == pytest.approx(-sb["y"], abs=1e-9)
        assert sa["psi"] == pytest.approx(-sb["psi"], abs=1e-12)
        assert sa["phi"] == pytest.approx(-sb["phi"], abs=1e-12)
    assert a.state()["r"] > 0  # more thrust to port turns to starboard (psi increasing)


def test_zero_input_decays_to_rest():
    v = _otter(payload_weight_load=False)
    v.set_state(u=2.0, v=0.3, r=0.2)
    v.step(60.0)
    s = v.state()
    assert max(abs(s[k]) for k in ("u", "v", "w", "p", "q", "r")) < 1e-4
    assert abs(s["z"]) < 1e-4 and abs(s["theta"]) < 1e-4


def test_fossens_payload_load_trims_the_boat_and_it_creeps_as_predicted():
    """With g_0 on the force side (Fossen's simulator) the boat at rest settles trimmed and
    creeps ahead at -sin(theta) m_p g / |X_u|: a property of that model, kept for fidelity."""
    v = _otter(payload=25.0)
    v.set_state(u=2.0, v=0.3, r=0.2)
    v.step(200.0)
    s = v.state()
    x_u = 24.4 * 9.81 / 3.0864
    assert s["theta"] < -0.02 and s["z"] > 0.03
    assert s["u"] == pytest.approx(-math.sin(s["theta"]) * 25 * 9.81 / x_u, rel=0.02)
    assert abs(s["v"]) < 1e-4 and abs(s["r"]) < 1e-4


def test_steady_speed_at_full_thrust_is_near_u_max():
    v = _otter(payload=25.0)
    v.command({"shaft_speed_port": 1e6, "shaft_speed_starboard": 1e6})  # saturates to n_max
    assert v.saturated == 1
    v.step(60.0)
    u_max = 3.0864
    assert v.state()["u"] == pytest.approx(u_max, rel=0.05)


def test_shaft_speed_follows_command_with_its_time_constant():
    v = _otter()
    v.command({"shaft_speed_port": 50.0, "shaft_speed_starboard": 50.0})
    v.step(0.1)  # one time constant
    assert v.state()["shaft_speed_port"] == pytest.approx(50.0 * (1 - math.exp(-1)), rel=0.02)


def test_current_carries_a_stopped_vessel_along():
    ps = load_params(
        "otter", overrides={"current_speed": 0.5, "current_direction": math.pi / 2, "payload_weight_load": False}
    )
    v = Vessel("otter", ps)
    v.step(60.0)
    y60 = v.state()["y"]
    v.step(10.0)
    s = v.state()
    assert (s["y"] - y60) / 10.0 == pytest.approx(0.5, rel=0.01)  # drifts east with the current
    # the impulsive start yaws it a few degrees (Munk moment); then it simply drifts
    assert abs(s["x"]) < 0.05 and abs(s["psi"]) < 0.15 and abs(s["r"]) < 1e-4


def test_interpreted_and_compiled_kernels_are_one_implementation():
    import json
    import os
    import subprocess
    import sys

    code = (
        "import json; from shipsim.services.dynamics.vessel import Vessel, load_params\n"
        "out = {}\n"
        "for kind, cmd in (('otter', {'shaft_speed_port': 90.0, 'shaft_speed_starboard': 40.0}),"
        " ('onrt', {'rudder_angle': 0.3, 'shaft_speed': 56.34})):\n"
        "    v = Vessel(kind, load_params(kind)); v.set_state(u=1.0); v.command(cmd); v.step(4.0)\n"
        "    out[kind] = v.x.tolist()\n"
        "print(json.dumps(out))"
    )
    runs = []
    for env in ({}, {"SHIPSIM_NO_JIT": "1"}):
        p = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env={**os.environ, **env}
        )
        assert p.returncode == 0, p.stderr
        runs.append(json.loads(p.stdout))
    for kind in ("otter", "onrt"):
        np.testing.assert_allclose(runs[0][kind], runs[1][kind], rtol=1e-9, atol=1e-12)
