"""The cost of a run's encounter fields (CPA, types, COLREG scores) at the end of a run.

Run: ``python -m benchmarks.bench_colreg``. Straight tracks sampled at 10 Hz (the control
rate) for 600 s (the default time limit): 6 001 states per vessel, one own ship against 1, 3
and 10 targets (:func:`shipsim.common.colreg_score.evaluate` and ``summary_fields``). The
baseline is the wall time of the simulated run itself at the composed runs' measured 120x
real time (docs/benchmarks.md): the ratio says how many times cheaper the scoring is than
the run it scores.
"""

from __future__ import annotations

import json
import math

import numpy as np

from benchmarks.common import emit, machine, per_call_us
from shipsim.common import colreg_score
from shipsim.common.encounters import Track

SIM_S, HZ, RUN_X = 600.0, 10.0, 120.0


def straight(vid, start, heading_deg, speed):
    t = np.arange(0.0, SIM_S + 0.5 / HZ, 1.0 / HZ)
    h = math.radians(heading_deg)
    vn, ve = speed * math.cos(h), speed * math.sin(h)
    n = len(t)
    return Track(vid, t, start[0] + vn * t, start[1] + ve * t, np.full(n, h), np.full(n, vn), np.full(n, ve), 2.0)


def main() -> None:
    print(json.dumps({"machine": machine()}), flush=True)
    own = straight("own", (0, 0), 0, 1.5)
    for n in (1, 3, 10):
        tracks = {"own": own}
        for k in range(n):
            angle = 360.0 * k / n
            x, y = 600 + 400 * math.cos(math.radians(angle)), 400 * math.sin(math.radians(angle))
            tracks[f"t{k}"] = straight(f"t{k}", (x, y), angle + 180.0, 1.2)
        us = per_call_us(lambda: colreg_score.summary_fields(colreg_score.evaluate(tracks, ["own"], 100.0)), number=5)
        emit(
            f"colreg.targets_{n}",
            "encounter_fields",
            us / 1000.0,
            "ms",
            baseline=SIM_S / RUN_X * 1000.0,
            params={"states_per_vessel": len(own.t), "baseline": f"a {SIM_S:g} s run at {RUN_X:g}x real time"},
        )


if __name__ == "__main__":
    main()
