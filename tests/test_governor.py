"""The safety governor: free ranges, the stop/turn need, the limit, its parameters against the
dynamics models, the pilot's braking, and closed loops (composed) that never make contact."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from helpers import capability
from shipsim import sim
from shipsim.services.autonomy import governor, params
from shipsim.services.autonomy.pilot import Pilot
from shipsim.services.world import generate

N = 360
BEARINGS = math.pi - np.arange(N) * (2 * math.pi / N)  # paper eq. 11, 1 deg
DATA = Path(__file__).parent / "data"


def wall_ahead(distance: float, half_length: float = 50.0) -> np.ndarray:
    """Ranges to a wall across the bow at ``distance`` m (x = distance, |y| <= half_length)."""
    with np.errstate(divide="ignore"):
        r = distance / np.cos(BEARINGS)
    y = r * np.sin(BEARINGS)
    return np.where((np.cos(BEARINGS) > 1e-9) & (np.abs(y) <= half_length) & (r <= 30.0), r, np.inf)


@pytest.fixture(params=["otter", "onrt"])
def gov(request):
    return params.load_governor(request.param)


def test_free_range_of_a_wall_across_the_bow_is_its_distance_less_the_bow(gov):
    r = wall_ahead(10.0)
    ahead, side, back = governor.free_ranges(
        r, BEARINGS, np.array([0.0, math.pi / 2, math.pi]), gov.half_width, gov.bow
    )
    assert ahead == pytest.approx(10.0 - gov.bow, abs=1e-6)
    assert side == math.inf and back == math.inf  # the wall is not in those corridors
    # a post just outside the corridor does not count, one just inside does
    post = np.full(N, np.inf)
    k = int(np.argmin(np.abs(BEARINGS - math.atan2(gov.half_width + 0.05, 8.0))))
    post[k] = math.hypot(8.0, gov.half_width + 0.05)
    assert governor.free_ranges(post, BEARINGS, np.array([0.0]), gov.half_width, gov.bow)[0] == math.inf
    post[k] = math.hypot(8.0, math.tan(BEARINGS[k]) * 8.0)
    inside = governor.free_ranges(post, BEARINGS, np.array([0.0]), gov.half_width + 0.2, gov.bow)[0]
    assert inside == pytest.approx(8.0 - gov.bow, abs=1e-6)
    # a return nearer than the sensor's minimum blocks everything
    r[0] = -np.inf
    assert (governor.free_ranges(r, BEARINGS, BEARINGS, gov.half_width, gov.bow) == 0).all()


def test_the_limit_is_the_fastest_speed_whose_need_fits(gov):
    for d in (0.5, 2.0, 5.0, 8.0, 12.0, 40.0):
        v = governor.fastest_within(d, gov)
        assert 0.0 <= v <= gov.max_speed
        if v > 0:
            assert governor.need(np.array([v]), gov)[0] + gov.buffer <= d + 1e-9
        if v < gov.max_speed:  # a little faster would not fit
            assert governor.need(np.array([v + 1e-3]), gov)[0] + gov.buffer > d
    assert governor.fastest_within(gov.buffer, gov) == 0.0
    speeds = [governor.fastest_within(d, gov) for d in np.linspace(0, 30, 61)]
    assert all(b >= a for a, b in zip(speeds, speeds[1:]))  # more room, never slower


def test_open_water_is_clear_a_near_wall_limits_and_a_box_stops(gov):
    clear = governor.speed_limit(np.full(N, np.inf), BEARINGS, 0.0, gov)
    assert clear.reason == "clear" and clear.speed == gov.max_speed
    near = governor.speed_limit(wall_ahead(gov.bow + gov.buffer + 1.0), BEARINGS, 0.0, gov)
    assert near.reason == "range_ahead" and 0.0 < near.speed < gov.max_speed
    assert near.free_range == pytest.approx(gov.buffer + 1.0, abs=1e-6)
    turning = governor.speed_limit(wall_ahead(gov.bow + gov.buffer + 1.0), BEARINGS, math.radians(90), gov)
    assert turning.reason == "range_ahead"  # turning away from it: still limited along the heading
    boxed = governor.speed_limit(np.full(N, gov.bow + 0.5), BEARINGS, 0.0, gov)
    assert boxed.reason == "no_safe_bearing" and boxed.speed == 0.0


def test_the_compiled_limit_is_the_numpy_specification_bit_for_bit(gov):
    """speed_limit (numba) against speed_limit_reference (numpy) on random scans: open water,
    scattered returns, walls close by, returns nearer than the minimum, any desired heading,
    three scan layouts and an empty scan; every field equal, not close."""
    rng = np.random.default_rng(20261219)
    compared = {"clear": 0, "range_ahead": 0, "range_desired": 0, "no_safe_bearing": 0}
    for n in (360, 90, 7, 0):
        bearings = math.pi - np.arange(n) * (2 * math.pi / max(n, 1))
        for trial in range(400 if n else 2):
            r = rng.uniform(0.2, 35.0, n)
            r[rng.random(n) < rng.uniform(0.0, 1.0)] = np.inf
            if n and trial % 4 == 0:
                r[rng.random(n) < 0.3] = rng.uniform(0.3, 4.0)
            if n and trial % 53 == 0:
                r[rng.integers(n)] = -np.inf
            desired = float(rng.uniform(-math.pi, math.pi))
            compiled = governor.speed_limit(r, bearings, desired, gov)
            reference = governor.speed_limit_reference(r, bearings, desired, gov)
            assert compiled == reference, (n, trial)
            compared[reference.reason] += 1
    assert all(compared.values()), compared  # every kind of limit was among the cases


def test_the_desired_heading_limits_when_it_is_the_shorter():
    g = params.load_governor("otter")
    r = np.full(N, np.inf)
    side = np.abs(BEARINGS - math.radians(60)) < math.radians(3)
    r[side] = g.bow + g.buffer + 0.5
    lim = governor.speed_limit(r, BEARINGS, math.radians(60), g)
    assert lim.reason == "range_desired" and lim.speed < g.max_speed


@pytest.mark.parametrize("kind", ["otter", "onrt"])
def test_the_parameter_files_hold_what_the_dynamics_models_do(kind):
    """Steady speeds, stop distances (Otter full astern, ONRT coasting) and the 90 deg turn
    advance, measured again on the models, agree with the governor's parameter file."""
    g = params.load_governor(kind)
    for v, shaft, stop in list(zip(g.speeds, g.steady_shafts, g.stop_distances))[2::2]:
        assert capability.steady_speed(kind, shaft) == pytest.approx(v, rel=0.02, abs=0.01)
        u0, s = capability.stop_distance(kind, shaft, g.stopped_speed)
        assert s == pytest.approx(stop, rel=0.05, abs=0.02)
    assert capability.steady_speed(kind, g.steady_shafts[-1]) == pytest.approx(g.max_speed, rel=0.01)
    advance, transfer = capability.turn(kind, g.steady_shafts[-1])
    assert advance == pytest.approx(g.turn_advance, rel=0.05) and transfer == pytest.approx(g.turn_transfer, rel=0.05)


def test_the_onrt_cannot_stop_short_it_coasts():
    """Ahead-only MMG: with the propeller stopped the speed decays, it is not reversed; the
    coasting distance is many ship lengths (the governor's reason to count on turning away)."""
    u0, s = capability.stop_distance("onrt", 56.34, 0.25)
    assert s > 10 * 3.147
    u0, s = capability.stop_distance("otter", 70.0, 0.05)
    assert s < 1.0  # full astern stops the Otter within half its length


def _pilot(kind: str, governor_on: bool = True) -> Pilot:
    return Pilot(
        params.load(kind, overrides={"governor": governor_on}),
        np.zeros((0, 2)),
        (100.0, 0.0),
        3.0,
        lidar_period=0.1,
        governor_params=params.load_governor(kind),
    )


def test_the_otter_brakes_astern_and_the_onrt_slows_to_steerage_before_a_wall():
    otter = _pilot("otter")
    d = otter.step(0.0, 0, 0, 0, wall_ahead(2.5), BEARINGS, 0.0, surge=1.4)
    assert d.limit.reason == "range_ahead" and d.limit.speed < 0.8  # 1.5 m free: 0.75 m/s
    assert d.command["shaft_speed_port"] < 0 and d.command["shaft_speed_starboard"] < 0  # astern
    onrt = _pilot("onrt")
    d = onrt.step(0.0, 0, 0, 0, wall_ahead(4.0), BEARINGS, 0.0, surge=1.1)
    assert d.limit.speed < 0.5 and d.command["shaft_speed"] == onrt.gov.steerage_shaft  # not stopped: it steers
    boxed = _pilot("onrt").step(0.0, 0, 0, 0, np.full(N, 2.0), BEARINGS, 0.0, surge=1.1)
    assert boxed.limit.reason == "no_safe_bearing" and boxed.command["shaft_speed"] == 0.0
    # in open water both run at their cruise shaft speed, as without the governor
    assert (
        _pilot("otter").step(0.0, 0, 0, 0, np.full(N, np.inf), BEARINGS, 0.0, surge=1.4).command
        == _pilot("otter", False).step(0.0, 0, 0, 0, np.full(N, np.inf), BEARINGS, 0.0, surge=1.4).command
    )


def test_the_governed_shaft_rises_no_faster_than_its_rate():
    pilot = _pilot("otter")
    g = pilot.gov
    pilot.step(0.0, 0, 0, 0, wall_ahead(2.5), BEARINGS, 0.0, surge=0.0)
    slow = pilot.last_shaft
    pilot.step(0.1, 0, 0, 0, np.full(N, np.inf), BEARINGS, 0.0, surge=0.0)
    assert pilot.last_shaft == pytest.approx(slow + 0.1 * g.shaft_rise_rate)


def platform_fingerprint() -> str:
    """What decides the last bits of the floating point here: the CPU, the SIMD code numpy
    dispatches to, numba's target CPU and both versions."""
    import platform

    import numba
    from llvmlite import binding
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    model = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    simd = "+".join(f for f in __cpu_dispatch__ if __cpu_features__.get(f))
    return (
        f"{platform.machine()} | {model} | llvm cpu {binding.get_host_cpu_name()} | "
        f"numpy {np.__version__} simd {simd} | numba {numba.__version__}"
    )


def test_governor_off_and_the_paper_pid_give_todays_outputs_on_scenario1_byte_for_byte(tmp_path):
    """Every payload on every key but the clock's and the services' health: SHA-256 per key
    against the recordings of scenario1 made before the governor existed (both vessels). The
    last bits of floating point depend on the platform, so a reference holds where it was
    made: the run must equal one reference, and must equal those recorded on this platform;
    on a platform with no reference of its own the test says how to record one."""
    import hashlib
    from collections import defaultdict

    from shipsim.common import mcapfile

    references = json.loads((DATA / "paper_scenario1_digest.json").read_text())["references"]
    here = platform_fingerprint()
    got = {}
    for vessel in ("onrt", "otter"):
        rec = tmp_path / f"{vessel}.mcap"
        sim.run("scenario1", vessel=vessel, record=rec, run_id="ref", governor=False, controller="paper")
        h, n = defaultdict(hashlib.sha256), defaultdict(int)
        for m in mcapfile.read(rec):
            key = m.topic.split("/", 2)[2]
            if key.startswith(("clock/", "svc/")):
                continue
            h[key].update(len(m.data).to_bytes(4, "little") + m.data)
            n[key] += 1
        got[vessel] = {k: {"messages": n[k], "sha256": h[k].hexdigest()} for k in sorted(h)}
    own = [r for r in references if r["platform"] == here]
    for r in own:
        assert got == r["digests"], f"the paper's algorithm changed its outputs on {here} (reference {r['recorded']})"
    if not own and not any(got == r["digests"] for r in references):
        pytest.skip(
            f"no reference recording for this platform ({here}): run commit 2c30298 (before the governor) "
            "here and add its digests to tests/data/paper_scenario1_digest.json"
        )


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
@pytest.mark.parametrize("kind", ["onrt", "otter"])
def test_the_paper_scenarios_complete_without_contact_with_the_governor(name, kind):
    s = sim.run(name, vessel=kind)
    assert s["governor"] is True and s["planner"] == "paper"
    assert s["controller"] == {"onrt": "paper", "otter": "smooth"}[kind]  # the defaults (docs/autonomy/index.md)
    assert s["outcome"] == "completed" and s["contacts"] == 0 and s["min_clearance_m"] > 0.5, s


#: Seeds of the random worlds of the no-contact test (default random worlds and hard benchmark
#: worlds: the ungoverned paper planner collides in some of them).
RANDOM_SEEDS = range(100, 110)
HARD_SEEDS = (502, 503, 505, 506, 508)


@pytest.mark.parametrize("world", [("random", s) for s in RANDOM_SEEDS] + [("hard", s) for s in HARD_SEEDS])
def test_the_governed_otter_never_makes_contact_in_a_static_world(tmp_path, world):
    level, seed = world
    text = (
        generate.random_scenario(seed, kind="otter")
        if level == "random"
        else generate.level_scenario(seed, level, "otter")
    )
    path = tmp_path / f"{level}-{seed}.toml"
    path.write_text(text)
    s = sim.run(str(path), vessel="otter")
    assert s["governor"] is True
    assert s["contacts"] == 0 and s["outcome"] != "collision", s
