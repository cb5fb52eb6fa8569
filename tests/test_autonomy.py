"""The paper planner, PID, waypoints and allocation, offline on synthetic scans."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from shipsim.services.autonomy import control, params, planners
from shipsim.services.autonomy.pid import HeadingPID
from shipsim.services.autonomy.pilot import Pilot
from shipsim.services.autonomy.planners.base import DANGER, OBSTACLE, SAFE
from shipsim.services.autonomy.planners.paper import PaperPlanner, wrap
from shipsim.services.autonomy.waypoints import WaypointManager

N = 360
BEARINGS = math.pi - np.arange(N) * (2 * math.pi / N)  # paper eq. 11, 1 deg
P = SimpleNamespace(r_avoid=10.0, half_beam=0.5, margin=0.5)


def idx(deg: float) -> int:
    return int(np.argmin(np.abs(wrap(BEARINGS - math.radians(deg)))))


def open_water():
    return np.full(N, np.inf)


def test_zones_follow_eqs_12_13_with_inf_safe_and_minus_inf_obstacle():
    r = open_water()
    r[idx(0)] = 5.0
    r[idx(90)] = 10.5
    r[idx(-90)] = -np.inf
    z = PaperPlanner(P).zones(r, BEARINGS)
    assert z[idx(0)] == OBSTACLE and z[idx(-90)] == OBSTACLE
    assert z[idx(90)] == SAFE  # 10.5 m > r_avoid
    assert z[idx(135)] == SAFE


def test_extra_danger_zones_widen_with_half_beam_plus_margin_at_that_range():
    planner = PaperPlanner(P)
    for rng in (2.0, 8.0):
        r = open_water()
        r[idx(0)] = rng
        z = planner.zones(r, BEARINGS)
        half = math.degrees(math.atan2(1.0, rng))  # (B/2 + margin) at r
        danger = [d for d in range(-60, 61) if z[idx(d)] == DANGER]
        assert max(danger) == pytest.approx(math.ceil(half), abs=1) and min(danger) == -max(danger)
    # nearer obstacles widen more
    r = open_water()
    r[idx(0)] = 2.0
    near = int(np.sum(planner.zones(r, BEARINGS) == DANGER))
    r[idx(0)] = 8.0
    assert near > int(np.sum(planner.zones(r, BEARINGS) == DANGER))


def test_goal_priority_when_the_goal_bearing_is_safe():
    plan = PaperPlanner(P).plan(open_water(), BEARINGS, psi=0.3, psi_goal=1.2)
    assert plan.mode == "goal" and plan.psi_d == pytest.approx(1.2)


def test_cost_argmin_picks_the_safe_bearing_nearest_the_goal():
    r = open_water()
    for d in range(-20, 31):  # an obstacle from -20 to +30 deg ahead, 6 m away
        r[idx(d)] = 6.0
    plan = PaperPlanner(P).plan(r, BEARINGS, psi=0.0, psi_goal=0.0)
    assert plan.mode == "avoid"
    edge = -20 - math.ceil(math.degrees(math.atan2(1.0, 6.0)))  # first safe ray past the danger zone
    assert math.degrees(plan.psi_d) == pytest.approx(edge - 1, abs=1.01)
    # costs: C_r = r_avoid on safe rays + C_psi (e <= 10: e, else 10 e)
    k = idx(-40)
    assert plan.costs[k] == pytest.approx(10.0 + 10 * 40.0, abs=1e-6)
    k = idx(-5)
    assert math.isinf(plan.costs[k])
    assert math.isinf(plan.costs[idx(-23)])  # inside the extra danger zone
    assert plan.costs[idx(-35)] > plan.costs[idx(-31)]  # pure heading-error ranking among safe rays


def test_cost_function_is_c_r_plus_c_psi_exactly():
    planner = PaperPlanner(P)
    r = open_water()
    r[idx(100)] = 12.0
    z = planner.zones(r, BEARINGS)
    c = planner.costs(r, BEARINGS, z, psi=0.0, psi_goal=math.radians(5))
    assert c[idx(5)] == pytest.approx(10.0)  # e = 0
    assert c[idx(12)] == pytest.approx(10.0 + 7.0)  # e = 7 <= 10
    assert c[idx(20)] == pytest.approx(10.0 + 150.0)  # e = 15 > 10: 10 e
    assert c[idx(100)] == pytest.approx(10.0 + 950.0)  # r = 12 > r_avoid: C_r = r_avoid


def test_wrap_around_at_plus_minus_180():
    r = open_water()
    for d in range(-15, 16):  # blocked ahead
        r[idx(d)] = 4.0
    # heading north-west-ish, goal bearing just across the +-180 line from the heading
    psi, goal = math.radians(175), math.radians(-178)
    plan = PaperPlanner(P).plan(r, BEARINGS, psi, goal)
    assert plan.mode == "avoid"
    e = abs(math.degrees(wrap(plan.psi_d - goal)))
    assert e < 30  # turned the short way around the blockage, across +-180, not 340 deg
    clear = PaperPlanner(P).plan(open_water(), BEARINGS, psi, goal)
    assert clear.mode == "goal" and clear.psi_d == pytest.approx(goal)


def test_no_safe_bearing_takes_the_longest_range():
    r = np.full(N, 3.0)
    r[idx(120)] = 8.0
    plan = PaperPlanner(P).plan(r, BEARINGS, 0.0, 0.0)
    assert math.degrees(plan.psi_d) == pytest.approx(120, abs=1)


@pytest.mark.parametrize("increment", [0.0, 5e-324, -5e-324, 1e-300, 2 * math.pi, -2 * math.pi])
@pytest.mark.parametrize("n", [1, 2, 360])
def test_any_valid_scan_geometry_gives_a_plan(increment, n):
    """What a LidarScan may carry (the schema fuzz sent a zero increment: the spans went to
    minus infinity as integers and the planner raised): a plan, a finite heading."""
    bearings = 0.5 + increment * np.arange(n)
    for r in (np.full(n, 0.5), np.full(n, np.inf), np.linspace(0.1, 50.0, n)):
        plan = PaperPlanner(P).plan(r, bearings, psi=0.0, psi_goal=1.0)
        assert math.isfinite(plan.psi_d) and len(plan.zones) == n


def test_planner_registry_rejects_unknown_names():
    assert "paper" in planners.PLANNERS
    with pytest.raises(ValueError, match="unknown planner"):
        planners.make("potential-field", P)


def test_pid_wraps_the_error_and_winds_up_no_further_than_its_limit():
    pid = HeadingPID(kp=1.0, ki=0.5, kd=0.0, limit=0.6, integral_limit=0.2)
    assert pid.update(math.radians(350), 0.1) == pytest.approx(-math.radians(10) - 0.5 * math.radians(10) * 0.1)
    pid.reset()
    for _ in range(1000):
        u = pid.update(2.0, 0.1)  # saturated for a long time
    assert u == 0.6 and abs(pid.ki * pid.integral) <= 0.2 + 1e-12
    # once the error flips, the output follows at once (no long windup tail)
    assert pid.update(-0.3, 0.1) < 0


def test_pid_derivative_acts_on_the_error_rate():
    pid = HeadingPID(kp=0.0, ki=0.0, kd=2.0, limit=10, integral_limit=0)
    pid.update(0.1, 0.1)
    assert pid.update(0.2, 0.1) == pytest.approx(2.0)


def test_waypoints_advance_within_the_acceptance_radius_then_complete():
    wm = WaypointManager([[10, 0], [20, 0]], (30, 0), 2.0)
    assert wm.update(0, 0) == (10, 0)
    assert wm.update(8.5, 0.5) == (20, 0)
    assert wm.update(29, 0) == (20, 0)  # in order: a skipped waypoint is still the target
    assert wm.update(19.5, 0) == (30, 0)
    assert wm.update(29, 0) is None and wm.complete
    psi, d = WaypointManager([], (0, 10), 1.0).bearing(0, 0)
    assert psi == pytest.approx(math.pi / 2) and d == 10  # east is +90 deg


def test_otter_allocation_inverts_paper_eq_9():
    p = params.load("otter")
    cmd = control.differential_command(20.0, p, 70.0)
    t = [
        (p.thrust_k_pos if n > 0 else p.thrust_k_neg) * n * abs(n)
        for n in (cmd["shaft_speed_port"], cmd["shaft_speed_starboard"])
    ]
    assert t[0] + t[1] == pytest.approx(2 * p.thrust_k_pos * 70.0**2)
    l1, l2 = -p.propeller_y, p.propeller_y  # port and starboard lever arms
    assert -l1 * t[0] - l2 * t[1] == pytest.approx(20.0)  # tau_N = -l1 T1 - l2 T2
    assert cmd["shaft_speed_port"] > cmd["shaft_speed_starboard"]  # starboard turn: more port thrust
    huge = control.differential_command(1e6, p, 70.0)
    assert huge["shaft_speed_port"] == p.shaft_speed_max and huge["shaft_speed_starboard"] == p.shaft_speed_min


def test_rudder_command_is_limited():
    p = params.load("onrt")
    assert control.rudder_command(5.0, p, 56.34) == {"rudder_angle": p.output_limit, "shaft_speed": 56.34}


def _pilot(kind="onrt"):
    return Pilot(
        params.load(kind),
        np.zeros((0, 2)),
        (100.0, 0.0),
        3.0,
        lidar_period=0.1,
        governor_params=params.load_governor(kind),
    )


def test_stale_scan_holds_psi_d_at_steerage_then_stops():
    pilot = _pilot()
    d = pilot.step(0.0, 0, 0, 0, open_water(), BEARINGS, 0.0)
    assert d.mode == "goal" and d.command["shaft_speed"] == 56.34
    d = pilot.step(0.1, 0, 0, 0.2, None, None, 0.35)  # older than 3 periods
    assert d.mode == "hold" and d.psi_d == pytest.approx(0.0) and d.command["shaft_speed"] == 30.0
    assert d.command["rudder_angle"] < 0  # still steering back to the held heading
    d = pilot.step(0.2, 0, 0, 0.2, None, None, 1.5)  # older than 10 periods
    assert d.mode == "stop" and d.command == {"rudder_angle": 0.0, "shaft_speed": 0.0}


def test_mission_complete_stops():
    pilot = _pilot("otter")
    d = pilot.step(0.0, 99.0, 0.5, 0.0, open_water(), BEARINGS, 0.0)
    assert d.mode == "complete" and d.command == {"shaft_speed_port": 0.0, "shaft_speed_starboard": 0.0}


@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_parameter_files_are_complete_and_documented(kind):
    p = params.load(kind)
    assert p.planner == "paper" and p.r_avoid > 0
    for name, info in params.AutonomyParams.model_fields.items():
        assert info.description, name
    with pytest.raises(params.ParamsError):
        params.load(kind, overrides={"r_avoid": -1})
    with pytest.raises(params.ParamsError):
        params.load(kind, overrides={"bogus": 1})


def test_goal_outside_a_partial_field_of_view_is_not_taken_as_safe():
    b = math.radians(45) - np.arange(91) * math.radians(1)  # 90 deg ahead, 1 deg steps
    plan = PaperPlanner(P).plan(np.full(91, np.inf), b, psi=0.0, psi_goal=math.radians(170))
    assert plan.mode == "avoid" and math.degrees(plan.psi_d) == pytest.approx(45, abs=1)  # the nearest seen way


def _zones_by_loop(planner, ranges, bearings):
    """The danger zones of Fig. 6 marked ray by ray, as first written: the oracle for the
    vectorised marking in PaperPlanner.zones."""
    r = np.asarray(ranges, dtype=float)
    zones = np.where(r > planner.r_avoid, SAFE, OBSTACLE).astype(np.uint8)
    obstacle = np.nonzero(zones == OBSTACLE)[0]
    if len(obstacle) and len(bearings) > 1:
        step = abs(float(bearings[1] - bearings[0]))
        full_turn = abs(step * len(bearings) - 2 * math.pi) < 1e-6
        rr = np.where(np.isfinite(r[obstacle]), np.maximum(r[obstacle], 1e-3), 1e-3)
        spans = np.ceil(np.arctan2(planner.half_beam + planner.margin, rr) / step - 1e-9).astype(int)
        n = len(bearings)
        danger = np.zeros(n, dtype=bool)
        for i, w in zip(obstacle, spans):
            if full_turn:
                danger[np.arange(i - w, i + w + 1) % n] = True
            else:
                danger[max(i - w, 0) : min(i + w, n - 1) + 1] = True
        zones[danger & (zones == SAFE)] = DANGER
    return zones


@pytest.mark.parametrize("fan_deg", [360, 270, 90])
def test_vectorised_danger_zones_equal_the_ray_by_ray_marking(fan_deg):
    rng = np.random.default_rng(np.random.SeedSequence(20261213))
    for _ in range(300):
        n = int(rng.integers(8, 721))
        bearings = math.radians(fan_deg) / 2 - np.arange(n) * (math.radians(fan_deg) / n)
        ranges = rng.uniform(0.0, 30.0, n)
        ranges[rng.random(n) < 0.3] = np.inf
        ranges[rng.random(n) < 0.02] = 0.0  # hull-touching returns: the widest spans, wrapping round
        ranges[rng.random(n) < 0.02] = np.nan
        planner = PaperPlanner(
            SimpleNamespace(
                r_avoid=float(rng.uniform(2, 20)), half_beam=float(rng.uniform(0.1, 2)), margin=float(rng.uniform(0, 2))
            )
        )
        np.testing.assert_array_equal(planner.zones(ranges, bearings), _zones_by_loop(planner, ranges, bearings))


def _plan_by_numpy(planner, ranges, bearings, psi, psi_goal):
    """Eqs. (14)-(16) and the choice in whole-array numpy, as first written: the oracle for
    the compiled loop of PaperPlanner.plan."""
    zones = _zones_by_loop(planner, ranges, bearings)
    r = np.asarray(ranges, dtype=float)
    e_psi = np.degrees(np.abs(wrap(psi + bearings - psi_goal)))
    c_psi = np.where(e_psi <= 10.0, e_psi, 10.0 * e_psi)
    c_r = np.where(r < planner.r_avoid, planner.r_avoid - r, planner.r_avoid)
    costs = np.where(zones == SAFE, c_r + c_psi, np.inf)
    goal_rel = float(wrap(psi_goal - psi))
    offsets = np.abs(wrap(bearings - goal_rel))
    nearest = int(np.argmin(offsets))
    step = abs(float(bearings[1] - bearings[0])) if len(bearings) > 1 else math.pi
    if zones[nearest] == SAFE and offsets[nearest] <= step / 2 + 1e-9:
        return float(wrap(psi_goal)), "goal", zones, costs
    k = int(np.argmin(costs)) if np.isfinite(costs).any() else int(np.argmax(np.where(np.isnan(r), -np.inf, r)))
    return float(wrap(psi + bearings[k])), "avoid", zones, costs


@pytest.mark.parametrize("fan_deg", [360, 270, 90])
def test_compiled_plan_equals_the_whole_array_numpy_plan_bit_for_bit(fan_deg):
    """Every output of the planner (zones, costs, psi_d, mode) equal to the numpy oracle on
    random scans, headings and goals (some ranges on a coarse
    grid and headings on bearing multiples)."""
    rng = np.random.default_rng(np.random.SeedSequence(20261215))
    modes = set()
    for trial in range(600):
        n = int(rng.integers(1, 721))
        inc = math.radians(fan_deg) / n
        bearings = math.radians(fan_deg) / 2 - np.arange(n) * inc
        if trial % 4 == 0:  # whole degrees, the goal straight ahead and blocked
            n, inc = fan_deg, math.radians(1)
            bearings = np.radians(fan_deg // 2 - np.arange(n, dtype=float))
        ranges = rng.uniform(0.0, 30.0, n) if trial % 2 else np.round(rng.uniform(0.0, 30.0, n))
        ranges[rng.random(n) < rng.uniform(0.3, 1.0)] = np.inf
        ranges[rng.random(n) < 0.02] = 0.0
        ranges[rng.random(n) < 0.02] = np.nan
        ranges[rng.random(n) < 0.02] = -np.inf
        psi = float(rng.uniform(-4, 4)) if trial % 3 else float(rng.integers(-20, 20) * inc)
        psi_goal = float(rng.uniform(-4, 4)) if trial % 5 else psi
        if trial % 4 == 0:
            psi = psi_goal = 0.0
            ranges[np.abs(bearings) < math.radians(rng.integers(1, 30))] = 1.0  # the goal blocked

        planner = PaperPlanner(
            SimpleNamespace(
                r_avoid=float(rng.uniform(2, 20)), half_beam=float(rng.uniform(0.1, 2)), margin=float(rng.uniform(0, 2))
            )
        )
        plan = planner.plan(ranges, bearings, psi, psi_goal)
        psi_d, mode, zones, costs = _plan_by_numpy(planner, ranges, bearings, psi, psi_goal)
        np.testing.assert_array_equal(plan.zones, zones)
        assert plan.costs.tobytes() == costs.tobytes()
        assert (plan.psi_d, plan.mode) == (psi_d, mode)
        modes.add(mode)
    assert modes == {"goal", "avoid"}


def test_a_scan_whose_ranges_and_bearings_differ_in_length_is_refused():
    with pytest.raises(ValueError, match="one bearing per range"):
        PaperPlanner(P).plan(np.ones(10), BEARINGS, 0.0, 0.0)
