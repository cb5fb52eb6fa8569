"""A vessel kind is one registry entry + its model module + its parameter file (docs "Adding a
vessel kind"): a toy first-order kind (tests/toykind) runs through the dynamics, a scenario, the
world, the LiDAR and the autonomy composed, without any other file knowing it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import pytest

from shipsim.common import vessels

TOY = Path(__file__).parent / "toykind"


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.syspath_prepend(str(TOY))
    kind = vessels.VesselKind(
        "toy",
        "toy_model",
        TOY / "toy.toml",
        "rudder_shaft",
        TOY / "toy_autonomy.toml",
        "first-order surge and Nomoto yaw (a test kind)",
    )
    monkeypatch.setitem(vessels.KINDS, "toy", kind)
    return kind


def test_the_toy_kind_is_read_from_its_entry_and_file(toy):
    assert "toy" in vessels.names() and "toy" in vessels.autonomous_names()
    assert (toy.length, toy.beam) == (2.0, 0.6)  # from toy.toml, not written anywhere else
    assert toy.fields == ("rudder_angle", "shaft_speed")


def test_the_toy_kind_integrates_its_own_equations(toy):
    from shipsim.services.dynamics.vessel import Vessel, load_params

    v = Vessel("toy", load_params("toy"))
    p = v.parameters.values
    n, delta = 56.34, 0.3
    v.command({"rudder_angle": 0.0, "shaft_speed": n})
    v.step(p.t_u)
    # T_u u_dot = k_u n - u from rest: u(T_u) = k_u n (1 - 1/e), RK4 at 0.02 s to ~1e-9
    assert v.state()["u"] == pytest.approx(p.k_u * n * (1 - math.exp(-1)), rel=1e-8)
    v.step(20 * p.t_u)
    u_ss = p.k_u * n
    assert v.state()["u"] == pytest.approx(u_ss, rel=1e-6) and v.state()["psi"] == 0.0
    assert v.command({"rudder_angle": 1.0, "shaft_speed": n})  # beyond 35 degrees: saturated
    v.command({"rudder_angle": delta, "shaft_speed": n})
    v.step(10 * p.t_r)
    s = v.state()
    # steady turn: r = K u delta, a circle of radius u / r = 1 / (K delta)
    assert s["r"] == pytest.approx(p.gain_k * u_ss * delta, rel=1e-4)
    xs, ys = [], []
    for _ in range(100):
        v.step(0.2)
        xs.append(v.state()["x"])
        ys.append(v.state()["y"])
    xs, ys = np.array(xs), np.array(ys)
    a = np.c_[2 * xs, 2 * ys, np.ones_like(xs)]
    cx, cy, c0 = np.linalg.lstsq(a, xs**2 + ys**2, rcond=None)[0]
    assert math.sqrt(c0 + cx**2 + cy**2) == pytest.approx(1 / (p.gain_k * delta), rel=1e-3)
    assert s["rudder_angle"] == delta and s["z"] == 0.0 and s["theta"] == 0.0
    from shipsim.services.autonomy import params as ap

    assert ap.load("toy").cruise_speed == pytest.approx(p.k_u * ap.load("toy").cruise_shaft_speed, rel=1e-4)


def test_the_toy_kind_sails_a_composed_scenario_to_its_goal(toy, tmp_path):
    from shipsim import sim
    from shipsim.common import codec
    from shipsim.common.mcapfile import read
    from shipsim.services.world import scenario as sc

    f = tmp_path / "toy.toml"
    f.write_text("""
name = "toy_run"
time_limit = 120
[[obstacles]]
kind = "circle"
id = "buoy"
center = [20, 0.5]
radius = 2
[[vessels]]
id = "own"
kind = "toy"
start = [0, 0]
[vessels.mission]
goal = [40, 0]
acceptance_radius = 3
""")
    s = sc.load(str(f))
    info = s.fleet().vessels[0]
    assert (info.kind, info.length, info.beam) == ("toy", 2.0, 0.6)
    summary = sim.run(str(f), run_id="toy", record=tmp_path / "toy.mcap")
    assert summary["outcome"] == "completed" and summary["contacts"] == 0, summary
    assert summary["min_clearance_m"] > 0.5  # it went round the buoy on its path
    states = [
        m for m in map(codec.decode, (r.data for r in read(tmp_path / "toy.mcap"))) if type(m).__name__ == "VesselState"
    ]
    assert states and {m.kind for m in states} == {"toy"}
    assert max(abs(m.y) for m in states) > 2.0  # it turned away from the buoy
    commands = [
        m
        for m in map(codec.decode, (r.data for r in read(tmp_path / "toy.mcap")))
        if type(m).__name__ == "ActuatorCommand"
    ]
    assert commands and {c.actuators.kind for c in commands} == {"rudder_shaft"}


def test_a_kind_that_is_not_registered_is_one_clear_error(tmp_path):
    from shipsim.services.world import scenario as sc

    f = tmp_path / "bad.toml"
    f.write_text(
        'name = "bad"\n[[vessels]]\nid = "own"\nkind = "toy"\nstart = [0, 0]\n[vessels.mission]\ngoal = [40, 0]\n'
    )
    with pytest.raises(sc.ScenarioError, match=r"kind: .*unknown vessel kind 'toy'; one of onrt, otter, kvlcc2"):
        sc.load(str(f))


def test_the_sites_table_of_kinds_is_the_registry():
    section = (Path(__file__).parents[1] / "docs" / "howto" / "vessel-model.md").read_text()
    rows = {
        line.split("|")[1].strip(" `"): [c.strip(" `") for c in line.split("|")[3:-1]]
        for line in section.splitlines()
        if line.startswith("| `")
    }
    kinds = list(vessels.KINDS.values())
    assert rows["name"] == [k.name for k in kinds]
    assert rows["actuator"] == [k.actuator for k in kinds]
    assert rows["params"] == [f"data/{k.params.name}" for k in kinds]
    assert rows["autonomy"] == [k.autonomy.name if k.autonomy else "None" for k in kinds]
    assert rows["governor"] == [k.governor.name if k.governor else "None" for k in kinds]
    assert rows["model"] == ["…" + k.model.removeprefix("shipsim.services.") for k in kinds]


def test_a_kind_without_governor_parameters_says_how_to_run_it(toy):
    from shipsim.common.paramfile import ParamsError
    from shipsim.services.autonomy import params

    with pytest.raises(ParamsError, match="governor off"):
        params.load_governor("toy")
    assert params.load("toy").governor is False  # its autonomy file says so
    assert params.load_governor("otter").stop_distances  # the built-in kinds have theirs
