"""Test helper: a Dask worker preload (``dask worker --preload dask_hold.py``) whose runs
hold their task: each writes a marker ``<run_id>.<pid>`` into ``$SHIPSIM_TEST_MARKERS`` and
then waits 600 s before running, so a test can kill this worker while it holds a task."""

import os
import time
from pathlib import Path

from shipsim import sim

_run = sim.run


def _held(scenario, **kw):
    Path(os.environ["SHIPSIM_TEST_MARKERS"], f"{kw.get('run_id')}.{os.getpid()}").write_text("")
    time.sleep(600)
    return _run(scenario, **kw)


sim.run = _held
