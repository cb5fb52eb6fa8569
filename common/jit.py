"""Optional numba compilation of the hot kernels.

May touch: numba (if installed), its on-disk cache folder. One implementation: the same
Python function runs compiled when numba is there and interpreted when it is not
(``SHIPSIM_NO_JIT=1`` forces the interpreter, e.g. to debug or to compare).

Compiled code is cached on disk so that a service starts in a fraction of a second after
the first run. numba invalidates a cache entry only when the entry's own file changes, not
when a kernel it calls (in another file) does; so the cache lives in a folder named after a
hash of every shipsim source file that compiles kernels (that uses ``@njit``) or holds
constants they compile in: change any kernel and everything recompiles. Only the files are
read, nothing is imported.
"""

from __future__ import annotations

import hashlib
import importlib.util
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


#: A module whose constants the kernels compile in says so with this text in a comment
#: (e.g. the state layout), so that changing it recompiles them too.
JIT_CONSTANTS = "shipsim-jit: constants"


def kernel_files() -> list[Path]:
    """This file and every source file of ``shipsim.services`` that compiles kernels or
    holds constants they compile in (:data:`JIT_CONSTANTS`)."""
    spec = importlib.util.find_spec("shipsim.services")  # locates, does not import it
    roots = list(spec.submodule_search_locations) if spec and spec.submodule_search_locations else []
    files = [Path(__file__).resolve()]
    for root in roots:
        for src in sorted(Path(root).rglob("*.py")):
            text = src.read_bytes()
            if b"@njit" in text or b"njit(fn)" in text or JIT_CONSTANTS.encode() in text:
                files.append(src.resolve())
    return files


def _cache_dir() -> str:
    digest = hashlib.sha256()
    for src in kernel_files():
        digest.update(src.name.encode() + b"\0" + src.read_bytes())
    root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "shipsim", "numba"
    )
    return os.path.join(root, digest.hexdigest()[:16])


if JIT:
    numba.config.CACHE_DIR = _cache_dir()


def njit(fn):
    """Compile ``fn`` in nopython mode (cached on disk) if numba is available."""
    if JIT:
        return _njit(cache=True, fastmath=False)(fn)
    return fn
