"""Test helper: a Dask worker preload (``dask worker --preload dask_other_version.py``) that
makes the worker's shipsim report another version, as a host with an older install would."""

import shipsim

shipsim.__version__ = "0.0.0+other"
