"""``shipsim replay RUN``: a run drawn again in the Rerun viewer (the work is
:mod:`shipsim.services.viewer.replay`)."""

from __future__ import annotations

import argparse

HELP = "draw a run again in the Rerun viewer, from its recording"
DESCRIPTION = (
    "Re-open runs/<id> in the Rerun viewer from recording.mcap alone: a window "
    "(--view, needs a display), the web viewer on loopback (--serve), or an "
    ".rrd (--rrd FILE). With none: a window where a display exists, else "
    "RUN/replay.rrd."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from shipsim.services.viewer import replay

    replay.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    from shipsim.services.viewer import replay

    return replay.main(args)
