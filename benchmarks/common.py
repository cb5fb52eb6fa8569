"""Helpers of every benchmark: repeated timing with medians, machine info, JSON lines.

Every entry prints one JSON object per line:
``{"name", "metric", "value", "unit", "baseline", "ratio", "params"}``.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator


def per_call_us(fn: Callable[[], object], *, number: int, repeat: int = 7) -> float:
    """Median over ``repeat`` runs of the mean time of one call, microseconds."""
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs)


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def emit(
    name: str, metric: str, value: float, unit: str, *, baseline: float | None = None, params: dict | None = None
) -> dict:
    """Print and return one result line; ``ratio`` = baseline / value (> 1: faster than baseline)."""
    row = {
        "name": name,
        "metric": metric,
        "value": round(value, 4),
        "unit": unit,
        "baseline": None if baseline is None else round(baseline, 4),
        "ratio": None if baseline is None else round(baseline / value, 3),
        "params": params or {},
    }
    print(json.dumps(row), flush=True)
    return row


@contextlib.contextmanager
def router(run: str) -> Iterator[str]:
    """A shipsim router process on a free loopback port while the block runs; yields its
    endpoint (``tcp/127.0.0.1:PORT``)."""
    from shipsim.deploy.launcher import free_port, wait_for_port

    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "shipsim.deploy.router", "--run", run, "--listen", endpoint],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        if not wait_for_port("127.0.0.1", port, 15):
            raise RuntimeError("router did not start")
        yield endpoint
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.wait(timeout=10)
