"""Planners by name or import path, the smoothed heading controller, and which layers every
summary names."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from shipsim import sim
from shipsim.services.autonomy import params, planners
from shipsim.services.autonomy.pid import HeadingPID
from shipsim.services.autonomy.smooth import SmoothHeadingPID

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture
def examples_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))


def test_a_planner_by_import_path_is_resolved_and_built(examples_on_path):
    cls = planners.resolve("gap_planner:GapPlanner")
    assert cls.name == "gap"
    p = cls(params.load("otter"))
    plan = p.plan(np.full(360, np.inf), math.pi - np.arange(360) * math.pi / 180, 0.0, 0.5)
    assert plan.psi_d == pytest.approx(0.5, abs=math.radians(1)) and plan.mode == "goal"


@pytest.mark.parametrize(
    "path, why",
    [
        ("no_such_module_xyz:Planner", "cannot import 'no_such_module_xyz'"),
        ("math:NoSuchPlanner", "has no 'NoSuchPlanner'"),
        ("math:pi", "is not a class with a plan"),
        ("json:JSONDecoder", "is not a class with a plan"),
        ("potential-field", "unknown planner"),
        (":Planner", "an import path is package.module:Class"),
    ],
)
def test_a_bad_planner_is_one_clear_line(path, why):
    with pytest.raises(ValueError, match=why.replace("(", r"\(")) as exc:
        planners.resolve(path)
    assert "\n" not in str(exc.value)


def test_shipsim_run_with_a_bad_planner_path_is_exit_2_with_one_line(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--compose",
            "all",
            "--out",
            str(tmp_path),
            "--planner",
            "nowhere_at_all:Planner",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "nowhere_at_all" in lines[0], proc.stderr
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def test_shipsim_run_takes_the_example_planner_and_the_layers(tmp_path):
    env = {**__import__("os").environ, "PYTHONPATH": str(EXAMPLES)}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--compose",
            "all",
            "--out",
            str(tmp_path),
            "--run-id",
            "gap",
            "--no-rrd",
            "--no-report",
            "--vessel",
            "otter",
            "--planner",
            "gap_planner:GapPlanner",
            "--governor",
            "off",
            "--controller",
            "smooth",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    summary = json.loads((tmp_path / "gap" / "summary.json").read_text())
    assert (summary["planner"], summary["governor"], summary["controller"]) == ("gap", False, "smooth")
    assert proc.returncode == (0 if summary["outcome"] == "completed" else 1)


def test_the_smooth_controller_has_no_derivative_kick_and_a_bounded_rate():
    kw = dict(kp=60.0, ki=2.0, kd=60.0, limit=60.0, integral_limit=10.0)
    paper = HeadingPID(**kw)
    smooth = SmoothHeadingPID(**kw, setpoint_rate=1.0, derivative_tau=0.2, output_rate=240.0)
    paper.heading(0.0, 0.0, 0.1), smooth.heading(0.0, 0.0, 0.1)
    # a setpoint step of 0.5 rad: the paper PID's derivative of the error kicks to the limit at once
    assert paper.heading(0.5, 0.0, 0.1) == 60.0
    u = smooth.heading(0.5, 0.0, 0.1)
    assert 0 < u <= 240.0 * 0.1 + 1e-12  # the rate limit; and no kick: kp * (setpoint rate * dt)
    assert u == pytest.approx(60.0 * 0.1 + 2.0 * 0.1 * 0.1)  # kp e + ki e dt: the reference moved 0.1 rad
    # a heading that swings: derivative on the measurement damps it, filtered
    outs = [smooth.heading(0.5, 0.05 * math.sin(k), 0.1) for k in range(50)]
    assert max(abs(b - a) for a, b in zip(outs, outs[1:])) <= 24.0 + 1e-9


def test_the_smooth_controller_settles_on_the_setpoint_like_the_paper_pid():
    """A first-order yaw model (T r' + r = K u): both controllers bring psi to psi_d."""
    for ctl in (
        HeadingPID(1.2, 0.02, 2.0, 0.61, 0.1),
        SmoothHeadingPID(1.2, 0.02, 2.0, 0.61, 0.1, setpoint_rate=1.0, derivative_tau=0.2, output_rate=0.61),
    ):
        psi, r = 0.0, 0.0
        for _ in range(600):
            u = ctl.heading(1.0, psi, 0.1)
            r += 0.1 * (0.5 * u - r) / 2.0
            psi += 0.1 * r
        assert psi == pytest.approx(1.0, abs=0.02)


def test_summaries_name_the_layers_and_the_command_rates():
    a = sim.run("scenario1", vessel="otter", controller="paper", max_time=30.0)
    b = sim.run("scenario1", vessel="otter", controller="smooth", max_time=30.0)
    assert (a["planner"], a["governor"], a["controller"]) == ("paper", True, "paper")
    assert b["controller"] == "smooth"
    for s in (a, b):
        assert set(s["command_rate_mean_abs"]) == {"shaft_speed_port", "shaft_speed_starboard"}
    # the paper PID chatters while the Otter avoids; the smooth controller much less
    assert b["command_rate_mean_abs"]["shaft_speed_port"] < 0.5 * a["command_rate_mean_abs"]["shaft_speed_port"]
