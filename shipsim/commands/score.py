"""``shipsim score TRACK.csv``: the encounters and COLREG scores of tracks from a file, as a
run's summary has them (the work is :mod:`shipsim.common.colreg_score`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

HELP = "score encounters of a track CSV: CPA, encounter type, COLREG rules 8 and 13-17"
DESCRIPTION = (
    "Read vessels' tracks from a CSV (columns t [s], vessel_id, x [m north], y [m east], "
    "psi_deg [heading, clockwise from north], sog [m/s], and optionally cog_deg, length [m], "
    "own [1 on the own ship's rows]; docs/autonomy/scores.md) and print, as JSON, "
    "cpa_min_m, r_min_m, colreg_score, encounter_types and every encounter of each own ship "
    "with every other vessel, scored as summary.json scores a run (Woerner 2018, Minne 2017). "
    "Exit 0, or 2 with one line per problem of the file."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("track", type=Path, metavar="TRACK.csv", help="the track file")
    p.add_argument(
        "--own",
        action="append",
        metavar="VID",
        help="an own ship (repeatable; default: the vessels flagged own=1 in the file, else the first vessel)",
    )
    p.add_argument(
        "--range",
        type=float,
        default=40.0,
        metavar="M",
        help="detection range, m: the AIS range, else the LiDAR's (default 40, the scenario LiDAR's default)",
    )
    p.add_argument(
        "--length", type=float, metavar="M", help="hull length, m, of vessels the file gives no length column for"
    )
    p.add_argument("--brief", action="store_true", help="print the run-level fields only (no per-encounter list)")


def run(args: argparse.Namespace) -> int:
    from shipsim.common import colreg_score, track_csv

    problems = []
    if not args.range > 0:
        problems.append(f"shipsim score: --range must be positive (got {args.range})")
    if args.length is not None and not args.length > 0:
        problems.append(f"shipsim score: --length must be positive (got {args.length})")
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return ExitStatus.USAGE
    try:
        tracks, flagged = track_csv.read(args.track, args.length)
    except track_csv.TrackFileError as exc:
        print(str(exc), file=sys.stderr)
        return ExitStatus.USAGE
    own = args.own or flagged or [next(iter(tracks))]
    unknown = [v for v in own if v not in tracks]
    if unknown:
        print("\n".join(f"shipsim score: --own {v}: no such vessel in {args.track}" for v in unknown), file=sys.stderr)
        return ExitStatus.USAGE
    fields = colreg_score.summary_fields(colreg_score.evaluate(tracks, own, args.range))
    if args.brief:
        fields.pop("encounters")
    print(json.dumps(fields, indent=2))
    return ExitStatus.OK
