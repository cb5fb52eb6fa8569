"""Optional numba compilation of the hot kernels.

May touch: numba (if installed). One implementation: the same Python function runs
compiled when numba is there and interpreted when it is not (``SHIPSIM_NO_JIT=1`` forces
the interpreter, e.g. to debug or to compare).
"""

from __future__ import annotations

import os

try:
    if os.environ.get("SHIPSIM_NO_JIT"):
        raise ImportError
    from numba import njit as _njit

    JIT = True
except ImportError:  # pragma: no cover - exercised with SHIPSIM_NO_JIT
    JIT = False


def njit(fn):
    """Compile ``fn`` in nopython mode (cached on disk) if numba is available."""
    if JIT:
        return _njit(cache=True, fastmath=False)(fn)
    return fn
