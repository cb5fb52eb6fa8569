"""The ``colreg`` planner: the SB-MPC cost, its parameters, and closed loops on Imazu cases
composed in one process (head-on, crossing give-way, stand-on against a give-way autonomy,
two colreg autonomies meeting), its inputs, and determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.bench_colreg_planner import meeting
from helpers.missions import MissionServer
from shipsim import sim
from shipsim.common import keys
from shipsim.services.autonomy import params as ap
from shipsim.services.autonomy import planners
from shipsim.services.autonomy.colreg_params import ParamsError, load_colreg
from shipsim.services.autonomy.planners import colreg as colreg_module
from shipsim.services.autonomy.planners.colreg import ColregPlanner
from shipsim.services.autonomy.planners.sbmpc import Targets, evaluate
from shipsim.services.world import imazu

L_OTTER, V_OTTER = 2.0, 1.414
#: The closed-loop tests run the cases compressed to this start distance, own lengths (the
#: built-in 111.1 L would take 5.6 times the simulated time; tests/test_imazu_geometry.py
#: checks the full-scale geometry, benchmarks/bench_colreg_planner.py measures it)
SHORT = 20.0


def one_target(x, y, vx, vy, port=False, ahead=False, hold=False, d_safe=22.0) -> Targets:
    a = np.array
    return Targets(a([x]), a([y]), a([vx]), a([vy]), a([port]), a([ahead]), a([hold]), a([d_safe]))


def choose(tg: Targets) -> tuple[float, float]:
    """The least-cost (offset deg, speed factor) for an Otter at the origin heading north."""
    p = load_colreg("otter")
    off = np.radians(np.repeat(p.course_offsets_deg, len(p.speed_factors)))
    fac = np.tile(p.speed_factors, len(p.course_offsets_deg))
    cost, _ = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, tg, 0.0, 1.0, p)
    k = int(np.argmin(cost))
    return math.degrees(off[k]), float(fac[k])


def test_the_sbmpc_turns_to_starboard_for_a_head_on_target_and_keeps_on_without_one():
    assert choose(Targets(*(np.zeros(0),) * 4, *(np.zeros(0, dtype=bool),) * 3, np.zeros(0))) == (0.0, 1.0)
    offset, _ = choose(one_target(80.0, 0.0, -V_OTTER, 0.0, port=True))
    assert offset >= 30.0  # a readily apparent starboard turn
    offset, _ = choose(one_target(80.0, 0.0, -V_OTTER, 0.0, port=False))
    assert offset != 0.0  # without the COLREG term it still avoids (either side)


def test_the_sbmpc_stands_on_while_holding_and_acts_once_released():
    tgt = dict(x=30.0, y=-30.0, vx=0.5 * V_OTTER, vy=0.5 * V_OTTER, port=True)  # crossing from port
    assert choose(one_target(**tgt, hold=True)) == (0.0, 1.0)
    offset, factor = choose(one_target(**tgt, hold=False))
    assert (offset, factor) != (0.0, 1.0) and offset >= 0.0  # acts, never to port (rule 17(c))


def test_unknown_or_bad_colreg_parameters_are_rejected():
    with pytest.raises(ParamsError, match="bogus"):
        load_colreg("otter", overrides={"bogus": 1.0})
    with pytest.raises(ParamsError, match="course_offsets_deg"):
        load_colreg("otter", overrides={"course_offsets_deg": [10.0, 30.0]})
    with pytest.raises(ParamsError, match="no colreg planner parameters"):
        load_colreg("kvlcc2")
    assert planners.resolve("colreg") is ColregPlanner


def encounter(summary: dict, target: str = "target1", own: str = "own") -> dict:
    (e,) = [e for e in summary["encounters"] if e["own"] == own and e["target"] == target]
    return e


def test_head_on_turns_to_starboard_and_passes_beyond_r_min():
    out = sim.run(imazu.scenario(1, "otter", start=SHORT), vessel="otter", planner="colreg", time_ratio=False)
    e = encounter(out)
    assert out["outcome"] == "completed" and not out["contacts"]
    assert e["type"] == "head_on" and e["starboard_deg"] >= 20.0 and e["port_deg"] < 5.0
    assert out["cpa_min_m"] >= out["r_min_m"]
    assert e["manoeuvre_onset_s"] < 2.0  # early: at AIS range


def test_a_crossing_from_starboard_is_given_way_to_starboard_and_astern():
    out = sim.run(imazu.scenario(2, "otter", start=SHORT), vessel="otter", planner="colreg", time_ratio=False)
    e = encounter(out)
    assert out["outcome"] == "completed" and out["cpa_min_m"] >= out["r_min_m"]
    assert e["type"] == "crossing_give_way" and e["starboard_deg"] >= 30.0 and e["port_deg"] < 5.0
    assert e["penalties"]["ahead"] == 0.0  # not across its bow


def test_the_stand_on_vessel_keeps_course_while_a_colreg_give_way_vessel_acts():
    out = sim.run(meeting(4, "otter", SHORT), planner="colreg", time_ratio=False)
    own = encounter(out)
    assert out["outcome"] == "completed" and not out["contacts"] and not out.get("target_contacts")
    assert own["type"] == "crossing_stand_on"
    assert own["starboard_deg"] < 5.0 and own["port_deg"] < 5.0  # course kept (rule 17 a(i))
    # on a collision course (imazu04 with keep targets collides): only the give-way vessel's action opened it
    assert own["cpa_m"] >= own["r_min_m"]
    assert own["penalties"]["course"] == 0.0 and own["penalties"]["port_turn"] == 0.0


def test_two_colreg_autonomies_meeting_head_on_both_turn_to_starboard(monkeypatch):
    receivers: dict[int, set] = {}
    sources: dict[int, set] = {}
    observe = ColregPlanner.observe_ais

    def spy(self, t, reports):
        receivers.setdefault(id(self), set()).update(r.vessel_id for r in reports)
        sources.setdefault(id(self), set()).update(r.source_id for r in reports)
        return observe(self, t, reports)

    monkeypatch.setattr(colreg_module.ColregPlanner, "observe_ais", spy)
    out = sim.run(meeting(1, "otter", SHORT), planner="colreg", time_ratio=False)
    a = encounter(out)
    assert out["outcome"] == "completed" and not out["contacts"]
    assert a["type"] == "head_on" and a["starboard_deg"] >= 20.0 and a["port_deg"] < a["starboard_deg"]
    assert a["penalties"]["starboard_to_starboard"] < 0.2  # port to port: the other turned to starboard too
    assert out["cpa_min_m"] >= out["r_min_m"]
    # each planner hears only its own vessel's AIS, of the other vessel
    assert sorted(map(sorted, receivers.values())) == [["own"], ["target1"]]
    assert sorted(map(sorted, sources.values())) == [["own"], ["target1"]]


def test_the_autonomy_of_a_colreg_vessel_subscribes_to_its_own_keys_only():
    from shipsim.common.host import Host
    from shipsim.services.autonomy.component import Autonomy

    host = Host("cr", None, strict=True)
    try:
        host.add(MissionServer())
        host.add(Autonomy(["own"], planner="colreg"))
        vessel_keys = {s.key for s in host._subs if "/vessel/" in s.key}
        assert vessel_keys == {keys.state("cr", "own"), keys.scan("cr", "own"), keys.ais("cr", "own")}
        assert all("/vessel/" in k or k.endswith("/clock/tick") for k in {s.key for s in host._subs})
    finally:
        host.close()


def test_a_colreg_run_is_deterministic():
    s = imazu.scenario(5, "otter", seed=5001)
    a = sim.run(s, vessel="otter", planner="colreg", time_ratio=False, max_time=25.0)
    b = sim.run(s, vessel="otter", planner="colreg", time_ratio=False, max_time=25.0)
    drop = ("wall_time_s", "real_time_factor")
    assert {k: v for k, v in a.items() if k not in drop} == {k: v for k, v in b.items() if k not in drop}
    assert a["planner"] == "colreg"


def test_the_planner_loads_per_vessel_parameters():
    for kind in ("otter", "onrt"):
        p = ColregPlanner(ap.load(kind))
        assert p.length == pytest.approx({"otter": 2.0, "onrt": 3.147}[kind])
        assert 0.0 in p.c.course_offsets_deg and 1.0 in p.c.speed_factors


def test_two_segment_candidates_hold_then_return_to_the_route():
    from shipsim.services.autonomy.planners import branching

    off, fac, t_r = branching.candidates(np.radians([0.0, 30.0]), np.array([1.0, 1.0]), np.array([10.0, 20.0]))
    assert list(np.degrees(off)) == pytest.approx([0.0, 30.0, 30.0, 30.0])  # (0, 1) is not branched
    assert list(t_r) == [math.inf, math.inf, 10.0, 20.0]
    times = np.arange(1, 61) * 1.0
    h = branching.headings(0.0, off, 0.25, t_r, np.zeros(4), 0.25, times)
    assert h[1, -1] == pytest.approx(math.radians(30.0)) and h[0, -1] == 0.0
    assert h[2, 9] == pytest.approx(math.radians(30.0)) and h[2, -1] == pytest.approx(0.0)  # turned back after 10 s
    assert np.all(np.diff(h[3, 20:]) <= 1e-12)  # after 20 s only back toward the route
    tg = one_target(60.0, 60.0, 0.0, -V_OTTER, port=True, ahead=True)  # crossing from starboard
    p = load_colreg("otter")
    a = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, tg, 0.0, 1.0, p)
    b = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, tg, 0.0, 1.0, p, t_return=np.full(4, math.inf))
    assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1])  # held over the horizon: as without returns
    none = Targets(*(np.zeros(0),) * 4, *(np.zeros(0, dtype=bool),) * 3, np.zeros(0))
    held = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, none, 0.0, 1.0, p)[0]
    back = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, none, 0.0, 1.0, p, t_return=t_r)[0]
    assert back[:2] == pytest.approx(held[:2]) and back[2] < back[3] < held[2]  # the offset costs while held


def test_the_planner_gives_way_with_a_turn_that_returns_when_it_is_clear_by_then():
    """Crossing from starboard: of the candidates clear of d_safe, one that turns to
    starboard for a while and then returns beats holding the turn over the horizon."""
    planner = ColregPlanner(ap.load("otter"))
    tg = one_target(60.0, 60.0, 0.0, -V_OTTER, port=True, ahead=True, d_safe=22.0)
    cost, dmin = evaluate(
        0.0,
        0.0,
        0.0,
        0.0,
        planner.offsets,
        planner.factors,
        V_OTTER,
        L_OTTER,
        tg,
        0.0,
        1.0,
        planner.c,
        t_return=planner.t_return,
    )
    k = int(np.argmin(cost))
    assert math.isfinite(planner.t_return[k]) and planner.offsets[k] > 0.0  # to starboard, then back
    assert dmin[k, 0] >= 22.0  # and clear of d_safe all the way


def test_with_stand_on_risk_when_moved_a_manoeuvre_owns_its_risk_to_the_held_target():
    tg = one_target(30.0, -30.0, 0.5 * V_OTTER, 0.5 * V_OTTER, port=True, hold=True)  # crossing from port, held
    off = np.radians([0.0, 30.0, -30.0, -60.0, 0.0])
    fac = np.array([1.0, 1.0, 1.0, 1.0, 0.5])
    cost = {}
    for flag in (False, True):
        p = load_colreg("otter", overrides={"stand_on_risk_when_moved": flag})
        cost[flag], dmin = evaluate(0.0, 0.0, 0.0, 0.0, off, fac, V_OTTER, L_OTTER, tg, 0.0, 1.0, p)
    assert cost[True][0] == cost[False][0] == pytest.approx(0.0)  # course and speed kept: its risk waits either way
    assert np.all(cost[True] >= cost[False] - 1e-12)
    risky = dmin[:, 0] < 22.0  # the moved candidates that come within d_safe of it
    assert risky[1:].any() and np.all(cost[True][1:][risky[1:]] > cost[False][1:][risky[1:]] + 1.0)


def ais(source: str, x: float, y: float, course_deg: float, sog: float = V_OTTER):
    from shipsim.common.messages import AisReport

    c = math.radians(course_deg)
    return AisReport(
        stamp=0.0, vessel_id="own", source_id=source, x=x, y=y, sog=sog, cog=c, heading=c, length=2.0, beam=1.08
    )


def test_a_manoeuvre_for_one_target_gives_up_standing_on_for_the_others():
    """Rule 17 holds the stand-on vessel's course and speed; once it turns for a ship it must
    give way to, that course is gone: every held target's risk counts from then on, and a
    stand-on encounter first met while it manoeuvres is not held at all (rules 2 and 8)."""
    planner = ColregPlanner(ap.load("otter"))
    far_port = ais("port", 60.0, -60.0, 90.0)  # crossing from port on a collision course: own ship stands on
    planner.observe_ais(0.0, [far_port])
    assert planner.decide(0.0, 0.0, 0.0, 0.0, 0.0, 1e3) == (0.0, 1.0)
    assert planner.encounters["port"].type == "crossing_stand_on" and not planner.encounters["port"].released
    planner.chi, planner.factor = planner.decide(0.0, 0.0, 0.0, 0.0, 0.0, 1e3)
    planner.observe_ais(0.0, [ais("starboard", 50.0, 50.0, -90.0)])  # crossing from starboard: give way
    planner.chi, planner.factor = planner.decide(0.0, 0.0, 0.0, 0.0, 0.0, 1e3)
    assert (planner.chi, planner.factor) != (0.0, 1.0) and planner.chi >= 0.0
    assert planner.encounters["starboard"].type == "crossing_give_way"
    assert planner.encounters["port"].released  # its risk counts for every candidate now
    planner.observe_ais(0.5, [ais("late", 40.0, -40.0, 90.0)])  # met while turning
    planner.decide(0.5, 0.0, 0.0, 0.0, 0.0, 1e3)
    assert planner.encounters["late"].type == "crossing_stand_on" and planner.encounters["late"].released


def test_near_the_goal_the_prediction_still_sees_a_target_closing():
    """The prediction ends where the ship could reach its waypoint, but covers at least
    ``reach_floor_lengths``: 2 L short of the goal a head-on ship 20 L away is still avoided
    (with the floor cut to 0.1 L it is not seen)."""
    seen = {}
    for floor in (0.1, None):
        over = {} if floor is None else {"reach_floor_lengths": floor}
        planner = ColregPlanner(ap.load("otter"), colreg_params=load_colreg("otter", overrides=over), length=L_OTTER)
        planner.observe_ais(0.0, [ais("ahead", 40.0, 0.0, 180.0)])
        plan = planner.plan_pose(0.0, 0.0, 0.0, 0.0, (4.0, 0.0), np.full(8, np.inf), np.linspace(-3, 3, 8), 0.0)
        seen[floor] = (planner.chi, planner.factor)
        assert plan.speed_factor == planner.factor
    assert seen[0.1] == (0.0, 1.0)
    assert seen[None] != (0.0, 1.0) and seen[None][0] >= 0.0  # to starboard, or slower
