"""Composed against one process per service: real-time factors measured in the same run.

``python -m benchmarks.bench_compose [--quick]``

Entries (recording included in every wall time):
- ``compose_all``: ``shipsim.sim.run`` with every component in this process and no Zenoh,
  scenario x vessel; value wall s per simulated s, baseline the paper's real time (so
  ``ratio`` is the real-time factor), params the CPU time per step of each component and of
  the host's own hand-over (the composed overhead).
- ``compose_all_vs_processes``: the real-time factor of ``compose_all`` over that of
  ``shipsim run`` (one process per service) on the same scenario and vessel, in this run.
- ``compose_sim``: ``shipsim run --compose sim`` (the simulator in one process on Zenoh, the
  autonomy in its own).
- ``bare_cores``: the same steps with the pure cores called one after another (judge,
  raycaster, vessel model, pilot; no messages), the floor the composed run approaches.
- ``message_floor``: what the contract alone costs per step, with no component and no
  delivery: every message of the composed run's own recording built again from its fields
  (the model's validation), encoded and added to a new recording; CPU s (this thread) per
  simulated s, so a lower bound of its wall time; ``ratio`` is the bare cores' over it.
  ``params`` give it per message type (of the last run) and the wall-time step budgets the
  two ``--compose all`` targets leave (10x the processes, 300x real time): a target can only
  be met where ``bare + floor`` fits its budget.
Full: scenario1 and scenario2 with both vessels, three runs each (median); ``--quick``:
scenario1, one run each.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from benchmarks.bench_stack import run_once
from benchmarks.common import emit, machine

PAPER_WALL_PER_SIM = 1.0
#: The control step of the paper's scenarios, s (10 Hz).
STEP_S = 0.1


def composed_once(scenario: str, vessel: str, out: Path) -> tuple[dict, dict]:
    """One composed run with its recording; (summary, CPU us per step per component)."""
    from shipsim import sim
    from shipsim.common import host as host_module

    cpu: dict[str, float] = defaultdict(float)
    original = host_module.Host._call

    def timed(self, item):  # CPU of each delivery, charged to the component that handles it
        t0 = time.thread_time()
        try:
            return original(self, item)
        finally:
            cpu[item[0].io.service] += time.thread_time() - t0

    host_module.Host._call = timed
    try:
        summary = sim.run(scenario, vessel=vessel, record=out / f"{scenario}-{vessel}.mcap")
    finally:
        host_module.Host._call = original
    steps = max(1, round(summary["sim_time_s"] / STEP_S))
    return summary, {name: round(1e6 * s / steps, 1) for name, s in sorted(cpu.items())}


def bare_cores(scenario: str, vessel: str) -> float:
    """Wall s per simulated s of the cores alone, stepped as the lockstep run steps them."""
    import numpy as np

    from shipsim.common.geometry import primitives
    from shipsim.services.autonomy import params as ap
    from shipsim.services.autonomy.pilot import Pilot
    from shipsim.services.dynamics.component import vessels_from_fleet
    from shipsim.services.lidar.raycast import Grid
    from shipsim.services.lidar.sensor import Lidar, generator
    from shipsim.services.world import scenario as sc
    from shipsim.services.world.judge import Judge
    from shipsim.services.world.referee import Referee

    s = sc.load(scenario).with_kind(vessel)
    fleet, geometry = s.fleet(), s.geometry()
    missions = {m.vessel_id: m for m in s.missions()}
    info = fleet.vessels[0]
    vid = info.vessel_id
    boat = vessels_from_fleet(fleet)[vid]
    seg, circ = primitives(geometry)
    grid = Grid(seg, circ)
    lidar = Lidar(info.lidar, generator(fleet.seed, vid))
    judge = Judge(geometry, {vid: (info.length, info.beam)})
    referee = Referee({vid: missions[vid]}, fleet.time_limit)
    m = missions[vid]
    p = ap.load(info.kind)
    gov = ap.load_governor(info.kind) if p.governor else None  # the composed run's own layers
    pilot = Pilot(p, m.waypoints, (m.goal.x, m.goal.y), m.acceptance_radius, 0.1, gov)
    bearings = lidar.bearings
    dt, k = fleet.control_dt, 0
    t0 = time.perf_counter()
    while True:
        st = boat.state()
        t = k * dt
        _, events = judge.assess({vid: (st["x"], st["y"], st["psi"])})
        call = referee.judge(
            t, {vid: (st["x"], st["y"])}, [(e.vessel_id, e.other_id) for e in events if e.event == "begin"]
        )
        if call.outcome != "running":
            break
        ranges = lidar.scan(grid, st["x"], st["y"], st["psi"], None)
        d = pilot.step(t, st["x"], st["y"], st["psi"], np.asarray(ranges, dtype=float), bearings, 0.0, surge=st["u"])
        boat.command(d.command)
        boat.step(dt)
        k += 1
    return (time.perf_counter() - t0) / max(t, dt)


def message_floor(recording: Path, steps: int, out: Path) -> tuple[float, dict[str, float]]:
    """CPU s per step to rebuild (validate), encode and record every message of
    ``recording`` (the fleet, geometry and mission once, all the rest per step); and µs per
    step of each message type."""
    from shipsim.common import codec, mcapfile

    decoded = []
    for r in mcapfile.read(recording):
        msg = codec.decode(r.data)
        decoded.append((r.topic, type(msg), {f: getattr(msg, f) for f in type(msg).model_fields}))
    clock = time.thread_time

    def replay(path: Path, per_type: dict | None) -> float:
        rec = mcapfile.Recording(path)
        t_start = clock()
        try:
            for topic, cls, fields in decoded:
                t0 = clock() if per_type is not None else 0.0
                msg = cls(**fields)
                rec.add(topic, codec.encode(msg), codec.encoding_of(cls), time.time_ns(), msg)
                if per_type is not None:
                    per_type[cls.__name__] += clock() - t0
        finally:
            rec.close()
        return clock() - t_start

    total = replay(out / "floor.mcap", None)  # the value: no clock read per message
    per_type: dict[str, float] = defaultdict(float)
    replay(out / "floor-by-type.mcap", per_type)
    return total / steps, {name: round(1e6 * s / steps, 1) for name, s in sorted(per_type.items())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    cases = [("scenario1", "onrt"), ("scenario1", "otter")]
    if not args.quick:
        cases += [("scenario2", "onrt"), ("scenario2", "otter")]
    repeat = 1 if args.quick else 3
    emit("machine", "info", 0, "", params=machine())
    from shipsim import sim

    sim.run("scenario1", vessel="otter", max_time=5.0)  # compile the kernels once, outside the timings
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for scenario, vessel in cases:
            params = {"scenario": scenario, "vessel": vessel, "runs": repeat}
            composed, processes, groups, bare, floor = [], [], [], [], []
            cpu, floor_types = {}, {}
            for i in range(repeat):
                summary, cpu = composed_once(scenario, vessel, out)
                composed.append(summary["wall_time_s"] / summary["sim_time_s"])
                steps = max(1, round(summary["sim_time_s"] / STEP_S))
                f, floor_types = message_floor(out / f"{scenario}-{vessel}.mcap", steps, out)
                floor.append(f / STEP_S)  # CPU s per simulated s
                s = run_once(out, f"p{i}-{scenario}-{vessel}", scenario, vessel, "--no-rrd", "--no-report")
                processes.append(s["wall_time_s"] / s["sim_time_s"])
                s = run_once(
                    out, f"g{i}-{scenario}-{vessel}", scenario, vessel, "--no-rrd", "--no-report", "--compose", "sim"
                )
                groups.append(s["wall_time_s"] / s["sim_time_s"])
                bare.append(bare_cores(scenario, vessel))
            c, p, g, b, f = (statistics.median(x) for x in (composed, processes, groups, bare, floor))
            emit(
                "compose_all",
                "wall_per_sim_s",
                c,
                "s/s",
                baseline=PAPER_WALL_PER_SIM,
                params=params | {"cpu_us_per_step": cpu, "outcome": summary["outcome"]},
            )
            emit(
                "compose_all_vs_processes",
                "wall_per_sim_s",
                c,
                "s/s",
                baseline=p,
                params=params | {"processes_real_time_factor": round(1 / p, 1)},
            )
            emit("compose_sim", "wall_per_sim_s", g, "s/s", baseline=PAPER_WALL_PER_SIM, params=params)
            emit(
                "bare_cores",
                "wall_per_sim_s",
                b,
                "s/s",
                baseline=PAPER_WALL_PER_SIM,
                params=params | {"composed_over_bare": round(c / b, 2)},
            )
            emit(
                "message_floor",
                "cpu_per_sim_s",
                f,
                "s/s",
                baseline=b,  # ratio: bare cores / floor (> 1: the contract costs less than the cores)
                params=params
                | {
                    "us_per_step": round(1e6 * f * STEP_S, 1),
                    "us_per_step_by_type": floor_types,
                    "bare_us_per_step": round(1e6 * b * STEP_S, 1),
                    # what a step may cost in all to meet each target, and what is left of
                    # it for delivery and the components' own logic after bare + floor
                    "budget_us_10x_processes": round(1e6 * p / 10 * STEP_S, 1),
                    "budget_us_300x": round(1e6 / 300 * STEP_S, 1),
                    "left_us_10x_processes": round(1e6 * (p / 10 - b - f) * STEP_S, 1),
                    "left_us_300x": round(1e6 * (1 / 300 - b - f) * STEP_S, 1),
                },
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
