"""Test helper: a Dask worker preload (``dask worker --preload dask_hold.py``) whose runs
hold their task: each writes a marker ``<run_id>.<pid>`` into ``$SHIPSIM_TEST_MARKERS`` and
then waits 600 s before running, so a test can kill this worker while it holds a task. With
``$SHIPSIM_TEST_HOLD_ONCE`` set, only the first run holds (a restarted worker runs on)."""

import os
import time
from pathlib import Path

from shipsim import sim

_run = sim.__dict__.setdefault("_unheld_run", sim.run)  # a preload may run twice in one worker process


def _held(scenario, **kw):
    markers = Path(os.environ["SHIPSIM_TEST_MARKERS"])
    if os.environ.get("SHIPSIM_TEST_HOLD_ONCE") and any(markers.iterdir()):
        return _run(scenario, **kw)
    (markers / f"{kw.get('run_id')}.{os.getpid()}").write_text("")
    time.sleep(600)
    return _run(scenario, **kw)


sim.run = _held
