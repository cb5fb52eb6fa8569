"""Planners on Imazu's 22 cases and their seeded variants: outcome, CPA against r_min,
time ratio and COLREG score per planner and vessel (docs/traffic.md, docs/autonomy/colreg.md).

``python -m benchmarks.bench_colreg_planner [--planners paper,keep,colreg] [--vessels otter,onrt]
[--cases 1-22] [--variants 100] [--seed 1] [--variant-start 0] [--no-base] [--workers 2] [--out FILE.json]
[--meet]``

Each run is ``shipsim.sim.run`` (composed, lockstep, the autonomy's defaults otherwise) of
``imazu<NN>`` and of the variants ``shipsim scenario random --imazu N --seed S``: ``--variants``
of them in total, spread over the cases in turn (case 1 seed S, case 2 seed S, ..., case 22
seed S, case 1 seed S+1, ...). One JSON line per planner and vessel (value: the share of runs
completed with no contact, ``cpa_min_m >= r_min_m`` and ``time_ratio <= 1.5``; params: the
counts, the mean ``colreg_score``, the least CPA over r_min, the largest time ratio, the
failing runs); ``--out`` also writes every run's row (and ``FILE.json.part``, a JSON line per
row as it comes). ``--meet``: the 22 cases with the first
target an ``autonomy`` vessel with the same planner (two autonomies meet), one line per vessel.
Process pool of ``--workers`` (at most 2 on the shared machine).

``time_ratio`` needs the own ship's route alone (``shipsim.sim.without_traffic``): it is run
once per distinct target-free scenario (its spec but its name and description; the seed
included), planner and vessel, before the runs with traffic, and shared by every run that
has it (the variants of all cases share the own route: 22 alone runs per planner and vessel
instead of one per completed run; the same settings give the same run, deterministic);
``--alone each`` runs it after each completed run instead (planners that mostly collide).
"""

from __future__ import annotations

import argparse
import math
import json
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from benchmarks.common import emit, machine

FIELDS = ("outcome", "contacts", "cpa_min_m", "r_min_m", "colreg_score", "time_ratio", "sim_time_s", "encounter_types")


def cases_arg(text: str) -> list[int]:
    """``1-22`` or ``1,5,9``: the case numbers."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def meeting(case: int, kind: str, start: float | None = None):
    """Case ``case`` for ``kind`` with its first target an ``autonomy`` vessel whose mission is
    its own course on to as far beyond the CPA point as it started before it; ``start`` as in
    :func:`shipsim.services.world.imazu.document` (a compressed case for short tests)."""
    from shipsim.services.world import imazu
    from shipsim.services.world import scenario as sc

    doc = imazu.document(case, kind, start=start)
    t = doc["traffic"][0]
    own = doc["vessels"][0]["mission"]
    cpa = (own["goal"][0] / 2.0, 0.0)  # the CPA point: halfway to the own goal (imazu.py)
    gx = 2.0 * cpa[0] - t["start"][0]
    gy = 2.0 * cpa[1] - t["start"][1]
    t["behaviour"] = "autonomy"
    t["mission"] = {"goal": [round(gx, 4), round(gy, 4)], "acceptance_radius": own["acceptance_radius"]}
    import tomli_w

    s = sc.parse(tomli_w.dumps(doc), f"imazu{case:02d}-meet")
    return s


def scenario_of(kind: str, case: int, seed: int | None, meet: bool):
    """The scenario of a job."""
    from shipsim.services.world import imazu

    return meeting(case, kind) if meet else imazu.scenario(case, kind, seed)


def alone_key(s) -> str:
    """The identity of the own route alone of ``s``: its target-free spec but the name and
    description, as JSON."""
    from shipsim.sim import without_traffic

    return json.dumps(without_traffic(s).spec.model_dump(mode="json", exclude={"name", "description"}), sort_keys=True)


def alone(job: tuple) -> dict:
    """The summary of the own route alone: (planner, vessel, case, seed or None, meet)."""
    from shipsim.sim import run, without_traffic

    planner, kind, case, seed, meet = job
    return run(without_traffic(scenario_of(kind, case, seed, meet)), vessel=kind, planner=planner, run_id="alone")


def one(job: tuple, alone_summary: dict | None = None) -> dict:
    """One run's row: (planner, vessel, case, seed or None, meet); ``alone_summary``: the run of
    its own route alone (:func:`alone`) for ``time_ratio`` (None: run here when needed)."""
    from shipsim.sim import add_time_ratio, run

    planner, kind, case, seed, meet = job
    s = scenario_of(kind, case, seed, meet)
    t0 = time.perf_counter()
    summary = run(s, vessel=kind, planner=planner, run_id="bench", time_ratio=False)
    add_time_ratio(summary, s, lambda _base: alone_summary if alone_summary is not None else alone(job))
    row = {"planner": planner, "vessel": kind, "case": case, "seed": seed, "meet": meet}
    row.update({k: summary.get(k) for k in FIELDS})
    row["target_contacts"] = summary.get("target_contacts")
    # Imazu's targets from abaft the beam start within r_min of the own ship: no planner can
    # keep r_min from them; the bound of each encounter is min(r_min, the range at the start)
    own = s.spec.vessels[0].start
    start = {v.id: math.hypot(v.start[0] - own[0], v.start[1] - own[1]) for v in s.spec.traffic}
    encs = [e for e in summary.get("encounters") or [] if e["own"] == "own"]
    row["cpa_over_bound"] = (
        round(min(e["cpa_m"] / min(e["r_min_m"], start[e["target"]]) for e in encs), 3) if encs else None
    )
    row["start_range_min_m"] = round(min(start.values()), 3)
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    return row


def passed(row: dict) -> bool:
    """Completed, no contact, CPA at least r_min, time ratio at most 1.5."""
    return (
        row["outcome"] == "completed"
        and not row["contacts"]
        and row["cpa_min_m"] is not None
        and row["cpa_min_m"] >= row["r_min_m"]
        and row["time_ratio"] is not None
        and row["time_ratio"] <= 1.5
    )


def aggregate(rows: list[dict]) -> dict:
    """Counts and figures of a planner's and vessel's runs."""
    out = {o: sum(r["outcome"] == o for r in rows) for o in ("completed", "collision", "stuck", "timeout", "error")}
    scores = [r["colreg_score"] for r in rows if r["colreg_score"] is not None]
    ratios = [r["time_ratio"] for r in rows if r["time_ratio"] is not None]
    cpa = [r["cpa_min_m"] / r["r_min_m"] for r in rows if r["cpa_min_m"] is not None]
    out.update(
        runs=len(rows),
        passed=sum(passed(r) for r in rows),
        cpa_below_r_min=sum(r["cpa_min_m"] is not None and r["cpa_min_m"] < r["r_min_m"] for r in rows),
        colreg_score_mean=round(statistics.fmean(scores), 4) if scores else None,
        cpa_over_r_min_min=round(min(cpa), 3) if cpa else None,
        feasible_cases=sum(r["start_range_min_m"] >= r["r_min_m"] for r in rows),
        feasible_cpa_below_r_min=sum(
            r["start_range_min_m"] >= r["r_min_m"] and (r["cpa_min_m"] is None or r["cpa_min_m"] < r["r_min_m"])
            for r in rows
        ),
        cpa_over_bound_min=min((r["cpa_over_bound"] for r in rows if r["cpa_over_bound"] is not None), default=None),
        time_ratio_over_1_5=sum(r["time_ratio"] is None or r["time_ratio"] > 1.5 for r in rows),
        time_ratio_max=round(max(ratios), 4) if ratios else None,
        time_ratio_median=round(statistics.median(ratios), 4) if ratios else None,
        failing=[f"{r['case']}" + (f"s{r['seed']}" if r["seed"] is not None else "") for r in rows if not passed(r)],
    )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--planners", default="paper,keep,colreg", help="planners, comma-separated (default %(default)s)")
    ap.add_argument("--vessels", default="otter,onrt", help="own-ship kinds, comma-separated (default %(default)s)")
    ap.add_argument("--cases", default="1-22", help="Imazu cases, e.g. 1-22 or 4,11,13 (default %(default)s)")
    ap.add_argument("--variants", type=int, default=100, help="seeded variants in total (0: none)")
    ap.add_argument("--seed", type=int, default=1, help="first variant seed")
    ap.add_argument(
        "--variant-start", type=int, default=0, help="index of the first variant in the spread (to run it in parts)"
    )
    ap.add_argument("--no-base", action="store_true", help="only the variants, not the 22 cases")
    ap.add_argument("--workers", type=int, default=2, help="runs at a time, one process each (default %(default)s)")
    ap.add_argument(
        "--alone",
        choices=("first", "each"),
        default="first",
        help="the route alone for time_ratio: once per distinct route, first (default), or per completed run",
    )
    ap.add_argument("--meet", action="store_true", help="two autonomies meet: the first target with the planner too")
    ap.add_argument("--out", default=None, help="write every row into this JSON file")
    args = ap.parse_args(argv)
    cases = cases_arg(args.cases)
    planners = args.planners.split(",")
    kinds = args.vessels.split(",")
    runs: list[tuple] = [] if args.no_base else [(c, None) for c in cases]
    first_variant = args.variant_start
    runs += [
        (cases[i % len(cases)], args.seed + i // len(cases))
        for i in range(first_variant, first_variant + args.variants)
    ]
    jobs = [  # the vessels in turn, so that a part run has both
        (p, k, c, s, args.meet)
        for p in planners
        for c, s in (runs if not args.meet else [(c, None) for c in cases])
        for k in kinds
    ]
    t0 = time.perf_counter()
    keys = [(j[0], j[1], alone_key(scenario_of(*j[1:]))) for j in jobs]
    first = {}
    for key, j in zip(keys, jobs):
        first.setdefault(key, j)
    with ProcessPoolExecutor(max_workers=max(1, min(args.workers, 2))) as pool:
        if args.alone == "first":
            alone_of = dict(zip(first, pool.map(alone, first.values())))
        else:  # each run's own, only when it completed (planners that mostly collide)
            alone_of = dict.fromkeys(first)
        rows = []
        for row in pool.map(one, jobs, [alone_of[k] for k in keys]):
            rows.append(row)
            if args.out:  # the rows so far, one JSON line each (a run stopped early keeps them)
                with open(args.out + ".part", "a") as f:
                    f.write(json.dumps(row) + "\n")
    wall = time.perf_counter() - t0
    for p in planners:
        for k in kinds:
            sel = [r for r in rows if r["planner"] == p and r["vessel"] == k]
            agg = aggregate(sel)
            emit(
                "colreg_planner" + ("_meet" if args.meet else ""),
                "pass_rate",
                agg["passed"] / max(1, agg["runs"]),
                "1",
                params={"planner": p, "vessel": k, **agg, "wall_s": round(wall, 1), "machine": machine()},
            )
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"date": time.strftime("%Y-%m-%d"), "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
