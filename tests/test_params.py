"""Parameter sets: every parameter documented with its unit, files complete, bad input refused."""

from __future__ import annotations

import math

import numpy as np

import pytest

from shipsim.common import vessels
from shipsim.services.dynamics import params
from shipsim.services.dynamics.vessel import CommandError, Vessel, load_params

KINDS = vessels.names()


@pytest.mark.parametrize("kind", KINDS)
def test_every_parameter_is_documented(kind):
    cls = vessels.get(kind).model_module().Params
    for name, info in cls.model_fields.items():
        assert info.description and len(info.description) > 8, f"{cls.__name__}.{name} undocumented"


@pytest.mark.parametrize("kind", KINDS)
def test_builtin_files_name_their_source_and_set_every_parameter(kind):
    ps = load_params(kind)
    assert ps.source.get("reference")
    doc = params.tomllib.loads(params.builtin_path(kind).read_text())
    assert set(doc["parameters"]) == set(vessels.get(kind).model_module().Params.model_fields)  # no silent defaults
    assert ps.assumed, "assumed values are marked"


def test_unknown_tables_and_values_are_refused(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(params.builtin_path("otter").read_text() + "\n[extras]\nx = 1\n")
    with pytest.raises(params.ParamsError, match=r"unknown table \[extras\]"):
        load_params("otter", f)
    with pytest.raises(params.ParamsError, match="hull_mass"):
        load_params("otter", overrides={"hull_mass": -1.0})
    with pytest.raises(params.ParamsError, match="unknown parameter"):
        load_params("otter", overrides={"hull_masss": 50})
    with pytest.raises(params.ParamsError, match="unknown vessel kind"):
        load_params("submarine")
    f.write_text("not toml [")
    with pytest.raises(params.ParamsError, match="not valid TOML"):
        load_params("otter", f)


def test_parse_overrides_types():
    assert params.parse_overrides(["a=1", "b=2.5", "c=true", "d=exponential", "e=-3"]) == {
        "a": 1,
        "b": 2.5,
        "c": True,
        "d": "exponential",
        "e": -3,
    }
    with pytest.raises(params.ParamsError):
        params.parse_overrides(["novalue"])


def test_commands_nan_rejected_out_of_range_saturated_and_counted():
    v = Vessel("otter", load_params("otter"))
    with pytest.raises(CommandError):
        v.command({"shaft_speed_port": math.nan, "shaft_speed_starboard": 1.0})
    with pytest.raises(CommandError):
        v.command({"shaft_speed_port": math.inf, "shaft_speed_starboard": 1.0})
    with pytest.raises(CommandError):
        v.command({"rudder_angle": 0.1, "shaft_speed": 1.0})
    assert v.rejected == 3 and v.u.tolist() == [0.0, 0.0]  # a rejected command changes nothing
    assert v.command({"shaft_speed_port": 500.0, "shaft_speed_starboard": -500.0})
    assert v.saturated == 1 and v.u[0] == pytest.approx(103.93, abs=0.01) and v.u[1] == pytest.approx(-101.74, abs=0.01)
    assert not v.command({"shaft_speed_port": 50.0, "shaft_speed_starboard": 50.0})


def test_a_period_that_is_not_a_multiple_of_dt_ends_with_a_short_step():
    a = Vessel("onrt", load_params("onrt"))
    b = Vessel("onrt", load_params("onrt"))
    for v in (a, b):
        v.set_state(u=1.0)
        v.command({"rudder_angle": 0.3, "shaft_speed": 56.34})
    a.step(0.03)  # 0.02 + 0.01
    b.step(0.02)
    b.dt = 0.01
    b.step(0.01)
    np.testing.assert_allclose(a.x, b.x, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError):
        a.step(math.nan)
    with pytest.raises(ValueError):
        Vessel("onrt", load_params("onrt"), method="leapfrog")


@pytest.mark.parametrize("kind", KINDS)
def test_footprint_dimensions_are_the_models(kind):
    p = load_params(kind).values
    entry = vessels.get(kind)
    assert (entry.length, entry.beam) == (p.length, p.beam)
    assert Vessel(kind, load_params(kind)).fields == entry.fields


def test_registry_actuator_fields_are_the_wire_messages_fields():
    from shipsim.common.messages import ACTUATOR_MESSAGES

    assert set(vessels.ACTUATORS) == set(ACTUATOR_MESSAGES)
    for tag, fields in vessels.ACTUATORS.items():
        assert fields == tuple(f for f in ACTUATOR_MESSAGES[tag].model_fields if f != "kind")


@pytest.mark.parametrize("kind", vessels.autonomous_names())
def test_autonomy_file_drives_the_kinds_actuators(kind, tmp_path):
    from shipsim.services.autonomy import params as ap

    assert ap.ACTUATION[ap.load(kind).actuation] == vessels.get(kind).actuator
    other = next(k for k in vessels.autonomous_names() if vessels.get(k).actuator != vessels.get(kind).actuator)
    with pytest.raises(ap.ParamsError, match="actuation"):
        ap.load(kind, vessels.get(other).autonomy)


def test_a_kind_without_autonomy_is_refused_by_the_autonomy_and_scenarios():
    from shipsim.services.autonomy import params as ap

    assert not vessels.get("kvlcc2").autonomous and "kvlcc2" not in vessels.autonomous_names()
    with pytest.raises(ap.ParamsError, match="not autonomous"):
        ap.load("kvlcc2")
    with pytest.raises(ValueError, match="unknown vessel kind 'submarine'; one of onrt, otter, kvlcc2"):
        vessels.get("submarine")
    with pytest.raises(ValueError, match="already registered"):
        vessels.register(vessels.get("onrt"))


@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_the_autonomys_nominal_speed_is_the_models_steady_speed_at_cruise_shaft_speed(kind):
    """cruise_speed (the benchmark's nominal speed) is physics, not a guess: the vessel model
    driven straight at cruise_shaft_speed from rest settles at it."""
    from shipsim.services.autonomy import params as autonomy_params

    a = autonomy_params.load(kind)
    v = Vessel(kind, load_params(kind))
    n = a.cruise_shaft_speed
    v.command(
        {"shaft_speed_port": n, "shaft_speed_starboard": n}
        if kind == "otter"
        else {"rudder_angle": 0.0, "shaft_speed": n}
    )
    v.step(150.0)
    u1 = v.state()["u"]
    v.step(50.0)
    assert v.state()["u"] == pytest.approx(u1, rel=1e-3)  # settled
    assert a.cruise_speed == pytest.approx(u1, rel=0.005)
