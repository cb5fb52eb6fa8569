"""``shipsim status``: what is alive on a shipsim network, from the services' own health.

May touch: the bus (queries only). Imports no service code.

Every service answers ``shipsim/<run>/svc/<name>/health``; one query on
``shipsim/<run or *>/svc/*/health`` through the router lists them all, with their state,
pid, uptime and counters.
"""

from __future__ import annotations

import os
import time

from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Health
from shipsim.common.zenoh_config import BusConfig

COLUMNS = ("run", "service", "state", "pid", "uptime_s", "received", "published", "rejected", "dropped")


def collect(connect: str, run: str | None, timeout: float = 2.0, config_file: str | None = None) -> list[dict]:
    """Health of every service answering through ``connect`` (one run, or all runs);
    ``config_file``: a Zenoh json5 file to join with (its own mode), e.g. a secure identity."""
    key = keys.health_any(run) if run else f"{keys.ROOT}/*/svc/*/health"
    rows = []
    replies: dict[str, bytes] = {}
    with Bus("status", run or "status", BusConfig.joining(connect, config_file)) as bus:
        # A new session learns the network's queryables a moment after it opens: ask until
        # two rounds in a row bring nobody new (or the time is up).
        deadline, grew = time.monotonic() + timeout, True
        while grew and time.monotonic() < deadline:
            before = len(replies)
            for k, payload, _ in bus.query_raw(key, timeout=max(0.1, deadline - time.monotonic())):
                replies[k] = payload
            grew = len(replies) > before or before == 0
            time.sleep(0.25)
    for k, payload in replies.items():
        try:
            h = codec.decode(payload, Health)
        except codec.DecodeError:
            continue
        if h.pid == os.getpid():
            continue  # this query's own session
        rows.append({"run": k.split("/")[1], "service": h.service, "state": h.state, "pid": h.pid,
                     "uptime_s": round(h.uptime, 1), "received": h.received, "published": h.published,
                     "rejected": h.rejected, "dropped": h.dropped, "last_error": h.last_error})
    return sorted(rows, key=lambda r: (r["run"], r["service"]))


def table(rows: list[dict]) -> str:
    """The rows as an aligned text table."""
    cells = [COLUMNS] + [tuple(str(r[c]) for c in COLUMNS) for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(COLUMNS))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in cells]
    errors = [f"  {r['service']}: last error: {r['last_error']}" for r in rows if r["last_error"]]
    return "\n".join(lines + errors)
