"""The whole distributed stack in lockstep: real-time factor, with and without the view.

``python -m benchmarks.bench_stack [--quick]``

Each entry is one ``shipsim run`` (router, recorder, world, dynamics, LiDAR, autonomy, clock:
separate processes, default rates: 10 Hz control and LiDAR, the dynamics' own step), with
``--no-rrd`` unless it measures the view. The value is wall seconds per simulated second
from the first to the last tick (the clock's own account); the baseline is the paper's
Unity-ROS system, which runs at real time (1 s per s), so ``ratio`` is the real-time
factor. Full: scenario1 and scenario2, ONRT and Otter, three runs each (median);
``--quick``: scenario1 only, one run each. Each entry's params carry the CPU time every
participant spent per step (its own log line at exit).

Beside them: the default window (several steps per tick) against one tick per step, and
the chain floor: what one lockstep step costs at the very least on this machine, a
VesselState passed round three processes (state -> scan -> command -> state are three
sequential hops in every step) with zero compute, through the same Bus the services use.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import emit, machine, router
from shipsim.common.lockstep import DEFAULT_WINDOW

PAPER_WALL_PER_SIM = 1.0  # the paper's testbed runs in real time


def run_once(out: Path, run_id: str, scenario: str, vessel: str, *extra: str) -> dict:
    """One ``shipsim run``; its summary (with the clock's wall time)."""
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            scenario,
            "--vessel",
            vessel,
            "--out",
            str(out),
            "--run-id",
            run_id,
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    summary = out / run_id / "summary.json"
    if not summary.exists():
        raise RuntimeError(f"shipsim run {scenario} failed ({p.returncode}): {p.stderr[-500:]}")
    return json.loads(summary.read_text())


CPU_LINE = re.compile(r" (\w+) INFO (\d+) steps: CPU (\d+) us per step in the main thread, (\d+) us in the process")


def cpu_per_step(run_dir: Path) -> dict:
    """CPU time per step of each participant, us (main thread, whole process), from its log."""
    out = {}
    for log in sorted((run_dir / "logs").glob("*.log")):
        for m in CPU_LINE.finditer(log.read_text(errors="replace")):
            out[m.group(1)] = {"main_thread_us": int(m.group(3)), "process_us": int(m.group(4))}
    return out


RING = r"""
import sys, time
from shipsim.common.bus import Bus
from shipsim.common.messages import RudderShaft, VesselState
from shipsim.common.service import stop_event
from shipsim.common.zenoh_config import BusConfig
i, n, endpoint, rounds, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), sys.argv[5]
stop = stop_event()
with Bus(f"ring{i}", "ring", BusConfig(connect=[endpoint])) as bus:
    inbox = bus.subscribe_queue(f"shipsim/ring/hop/{i}", VesselState)
    pub = bus.publisher(f"shipsim/ring/hop/{(i + 1) % n}", VesselState)
    bus.announce()
    if i == 0:
        state = VesselState(stamp=0.0, vessel_id="v", kind="onrt", x=1.0, y=2.0, psi=0.3,
                            actuators=RudderShaft(rudder_angle=0.1, shaft_speed=10.0))
        time.sleep(3.0)  # every peer linked
        times = []
        for k in range(rounds):
            t0 = time.perf_counter()
            pub.put(state)
            if inbox.get(timeout=5.0) is None:
                raise SystemExit("a ring hop lost the message")
            times.append(time.perf_counter() - t0)
        open(out, "w").write(" ".join(repr(t) for t in times))
    else:  # pass it on until the parent stops us
        while not stop.is_set():
            item = inbox.get(timeout=0.2)
            if item is not None:
                pub.put(item[1])
"""


def chain_floor(rounds: int, hops: int = 3) -> float:
    """Median time of one message round ``hops`` processes (peers linked through a router,
    as in ``shipsim run``), s."""
    with tempfile.TemporaryDirectory() as tmp, router("ring") as endpoint:
        out = Path(tmp) / "ring.txt"
        procs = []
        try:
            for i in range(hops - 1, -1, -1):  # node 0, which starts the rounds, last
                procs.append(
                    subprocess.Popen(
                        [sys.executable, "-c", RING, str(i), str(hops), endpoint, str(rounds), str(out)],
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.PIPE,
                    )
                )
            if procs[-1].wait(timeout=300) != 0:
                raise RuntimeError(f"ring failed: {procs[-1].stderr.read()[-300:]!r}")
            times = [float(t) for t in out.read_text().split()]
        finally:
            for p in procs:
                if p.poll() is None:
                    p.terminate()
                    p.wait(timeout=10)
            time.sleep(0.2)
    return statistics.median(times[len(times) // 10 :])  # the first tenth warms up


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_stack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="scenario1 only, one run each")
    args = ap.parse_args(argv)
    scenarios = ["scenario1"] if args.quick else ["scenario1", "scenario2"]
    repeat = 1 if args.quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for scenario in scenarios:
            for vessel in ("onrt", "otter"):
                bare, view, single = [], [], []
                for i in range(repeat):  # alternate, so that load drifts hit all alike
                    s = run_once(out, f"{scenario}-{vessel}-bare-{i}", scenario, vessel, "--no-rrd")
                    bare.append(s["wall_time_s"] / s["sim_time_s"])
                    cpu = cpu_per_step(out / f"{scenario}-{vessel}-bare-{i}")
                    if scenario == "scenario1":
                        s = run_once(out, f"{scenario}-{vessel}-view-{i}", scenario, vessel)
                        view.append(s["wall_time_s"] / s["sim_time_s"])
                        s1 = run_once(out, f"{scenario}-{vessel}-w1-{i}", scenario, vessel, "--no-rrd", "--window", "1")
                        single.append(s1["wall_time_s"] / s1["sim_time_s"])
                params = {
                    "scenario": scenario,
                    "vessel": vessel,
                    "runs": repeat,
                    "outcome": s["outcome"],
                    "sim_time_s": s["sim_time_s"],
                    **machine(),
                }
                b = statistics.median(bare)
                emit(
                    "stack",
                    "lockstep_wall_per_sim_s",
                    b,
                    "s/s",
                    baseline=PAPER_WALL_PER_SIM,
                    params=params
                    | {
                        "viewer": False,
                        "window": DEFAULT_WINDOW,
                        "real_time_factor": round(1 / b, 2),
                        "cpu_per_step": cpu,
                    },
                )
                if single:
                    w1 = statistics.median(single)
                    emit(
                        "stack",
                        "lockstep_wall_per_sim_s_window_1",
                        w1,
                        "s/s",
                        baseline=PAPER_WALL_PER_SIM,
                        params=params
                        | {
                            "viewer": False,
                            "window": 1,
                            "real_time_factor": round(1 / w1, 2),
                            "default_window_speedup": round(w1 / b, 3),
                        },
                    )
                if view:
                    v = statistics.median(view)
                    emit(
                        "stack",
                        "lockstep_wall_per_sim_s_viewer_on",
                        v,
                        "s/s",
                        baseline=b,
                        params=params
                        | {
                            "viewer": True,
                            "real_time_factor": round(1 / v, 2),
                            "slowdown_vs_viewer_off": round(v / b - 1, 3),
                        },
                    )
    dt = 0.1  # the default control period: one step
    floor = chain_floor(300 if args.quick else 2000)
    emit(
        "stack",
        "chain_floor_wall_per_sim_s",
        floor / dt,
        "s/s",
        baseline=PAPER_WALL_PER_SIM,
        params={
            "what": "one VesselState round 3 processes through the Bus, zero compute: the least a lockstep "
            "step (state -> scan -> command -> state) costs here",
            "round_us": round(floor * 1e6, 1),
            "ceiling_real_time_factor": round(dt / floor, 1),
            **machine(),
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
