"""``shipsim export foxglove RUN``: a run's recording as an MCAP that Foxglove draws (the work is
:mod:`shipsim.services.foxglove.export`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from ._util import error

HELP = "convert a run's recording for other tools (foxglove: an MCAP that Foxglove opens and draws)"
DESCRIPTION = (
    "Write a run's recording in a form another tool reads. `foxglove`: an MCAP with Foxglove's "
    "own schemas (scene with obstacles, hulls, missions and tracks; frame transforms; one "
    "LaserScan per scan; frames east-north-up and forward-left-up) and every message again as "
    "JSON with its JSON Schema, plus a layout file beside it. Needs the foxglove extra."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("format", choices=("foxglove",), help="what to write")
    p.add_argument(
        "run_dir",
        type=Path,
        metavar="RUN",
        help="a run folder (runs/<run-id>) holding recording.mcap, or a recording .mcap itself",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FILE.mcap",
        help="file to write (default RUN/foxglove.mcap; replaced if it exists); the layout goes beside "
        "it as FILE.layout.json",
    )


def run(args: argparse.Namespace) -> int:
    src: Path = args.run_dir
    recording = src if src.is_file() else src / "recording.mcap"
    if not recording.is_file():
        return error("export", f"no recording at {recording}")
    out = args.out or (recording.parent / "foxglove.mcap")
    if out.resolve() == recording.resolve():
        return error("export", f"--out {out} is the recording itself")
    try:
        from shipsim.services.foxglove.export import export
    except ImportError as exc:
        return error("export", f"needs the foxglove extra (pip install 'shipsim[foxglove]'): {exc}")
    try:
        done = export(recording, out)
    except OSError as exc:
        return error("export", f"cannot write {out}: {exc.strerror or exc}", ExitStatus.INFRA)
    scans = sum(n for topic, n in done.counts.items() if topic.startswith("/vessel/") and topic.endswith("/scan"))
    print(
        f"shipsim export: {done.path} ({done.messages} messages, {scans} scans"
        + (f", {done.skipped} undecodable payloads left out" if done.skipped else "")
        + f"); layout {done.layout}",
        file=sys.stderr,
    )
    return ExitStatus.OK
