"""Optional numba compilation of the hot kernels.

May touch: numba (if installed), its on-disk cache folder. One implementation: the same
Python function runs compiled when numba is there and interpreted when it is not
(``SHIPSIM_NO_JIT=1`` forces the interpreter, e.g. to debug or to compare).

Compiled code is cached on disk so that a service starts in a fraction of a second after
the first run. numba invalidates a cache entry only when the entry's own file changes, not
when a kernel it calls (in another file) does; so the cache lives in a folder named after a
hash of every file that holds a kernel (:data:`KERNEL_FILES`): change any kernel and everything recompiles.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

try:
    if os.environ.get("SHIPSIM_NO_JIT"):
        raise ImportError
    import numba
    from numba import njit as _njit

    JIT = True
except ImportError:  # pragma: no cover - exercised with SHIPSIM_NO_JIT
    JIT = False


#: The files whose functions are compiled (one of them changed: recompile everything).
KERNEL_FILES = ("jit.py", "kinematics.py", "otter.py", "mmg.py", "integrators.py")


def _cache_dir() -> str:
    digest = hashlib.sha256()
    for src in sorted(Path(__file__).parent / name for name in KERNEL_FILES):
        digest.update(src.name.encode() + b"\0" + src.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "shipsim", "numba")
    return os.path.join(root, digest.hexdigest()[:16])


if JIT:
    numba.config.CACHE_DIR = _cache_dir()


def njit(fn):
    """Compile ``fn`` in nopython mode (cached on disk) if numba is available."""
    if JIT:
        return _njit(cache=True, fastmath=False)(fn)
    return fn
