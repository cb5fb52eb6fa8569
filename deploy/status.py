"""``shipsim status``: what is alive on a shipsim network, from the services' own health.

May touch: the bus (queries only). Imports no service code.

Every service answers ``shipsim/<run>/svc/<name>/health``; one query on
``shipsim/<run or *>/svc/*/health`` through the router lists them all, with their state,
pid, uptime and counters.

Where to join, first match wins: an endpoint given (``--connect``), a launch file's router,
the ``connect`` endpoints of the Zenoh config file given, ``tcp/127.0.0.1:7447``. A
network that cannot be reached (a client that finds no router) raises :class:`Unreachable`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import Health
from shipsim.common.zenoh_config import DEFAULT_ROUTER_ENDPOINT, BusConfig, ConfigError, file_endpoints

from .up import connect_endpoint

COLUMNS = ("run", "service", "state", "pid", "uptime_s", "received", "published", "rejected", "dropped")


class Unreachable(RuntimeError):
    """The network could not be joined (one line: where, and Zenoh's reason)."""


@dataclass(frozen=True)
class Target:
    """Where ``shipsim status`` joins: an endpoint, and/or a Zenoh json5 file.

    ``connect`` None: the file's own ``connect`` endpoints, or the default router endpoint
    when there is no file or it names none.
    """

    connect: str | None = None
    config_file: str | None = None

    def endpoints(self) -> list[str]:
        """The endpoints the session connects to.

        Raises
        ------
        ConfigError
            If the config file cannot be read.
        """
        if self.connect:
            return [self.connect]
        return (file_endpoints(self.config_file) if self.config_file else []) or [DEFAULT_ROUTER_ENDPOINT]

    def bus_config(self) -> BusConfig:
        """The session's configuration (the file's own mode when there is a file)."""
        if self.connect:
            return BusConfig.joining(self.connect, self.config_file)
        if self.config_file and file_endpoints(self.config_file):
            return BusConfig.joining(None, self.config_file)  # the file's endpoints, as written
        return BusConfig.joining(DEFAULT_ROUTER_ENDPOINT, self.config_file)

    def __str__(self) -> str:
        try:
            return ", ".join(self.endpoints())
        except ConfigError:
            return str(self.connect or self.config_file)


def target_of_launch(launch) -> Target:
    """A launch file's router endpoint (reached from this host) and its ``observer_config``."""
    return Target(connect_endpoint(launch.router.listen), launch.observer_config)


def collect(target: Target | str, run: str | None, timeout: float = 2.0, config_file: str | None = None) -> list[dict]:
    """Health of every service answering through ``target`` (one run, or all runs).

    ``target`` may also be an endpoint string, with ``config_file`` a Zenoh json5 file to
    join with (its own mode), e.g. a secure identity.

    Raises
    ------
    ConfigError
        If the Zenoh configuration cannot be used.
    Unreachable
        If the session cannot be opened: nothing to join where the target says.
    """
    if isinstance(target, str):
        target = Target(target, config_file)
    key = keys.health_any(run) if run else f"{keys.ROOT}/*/svc/*/health"
    rows = []
    replies: dict[str, bytes] = {}
    config = target.bus_config()
    try:
        bus = Bus("status", run or "status", config)
    except (ConfigError, keys.InvalidIdError):
        raise
    except Exception as exc:  # zenoh.ZError: e.g. a client that finds no router
        reason = str(exc).split("  at ")[0].strip()
        raise Unreachable(f"cannot join the network at {target}: {reason}") from None
    with bus:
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
        rows.append(
            {
                "run": k.split("/")[1],
                "service": h.service,
                "state": h.state,
                "pid": h.pid,
                "uptime_s": round(h.uptime, 1),
                "received": h.received,
                "published": h.published,
                "rejected": h.rejected,
                "dropped": h.dropped,
                "last_error": h.last_error,
            }
        )
    return sorted(rows, key=lambda r: (r["run"], r["service"]))


def table(rows: list[dict]) -> str:
    """The rows as an aligned text table."""
    cells = [COLUMNS] + [tuple(str(r[c]) for c in COLUMNS) for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(COLUMNS))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in cells]
    errors = [f"  {r['service']}: last error: {r['last_error']}" for r in rows if r["last_error"]]
    return "\n".join(lines + errors)
