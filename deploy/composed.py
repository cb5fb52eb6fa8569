"""Composed runs: the services' components in one process, on one thread.

May touch: the service registry, the component host, the run folder it is given. Holds no
service logic: it builds each component from the run's settings and hosts them together.

Without a Zenoh configuration nothing leaves the process (``--compose all``): no router, no
session, messages handed over as the very bytes the wire would carry. With one
(``--publish``, or a group of services beside others in other processes) every message also
goes out on its usual key, and what other processes publish comes in.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from shipsim.common import keys
from shipsim.common.component import LAST, Component
from shipsim.common.host import Host
from shipsim.common.lockstep import DEFAULT_WINDOW
from shipsim.common.messages import ActuatorCommand, Clearance, Contact, Guidance, Verdict, VesselState
from shipsim.common.zenoh_config import BusConfig

from .registry import SERVICES
from .runstats import RunStats


@dataclass
class RunSettings:
    """What the components of one run are built from."""

    scenario: object
    """The :class:`~shipsim.services.world.scenario.Scenario` (kind and seed applied)."""
    mode: str = "lockstep"
    max_time: float | None = None
    planner: str | None = None
    window: int = DEFAULT_WINDOW
    record: Path | None = None
    """Write every message into this MCAP file."""
    step_timeout: float = 5.0
    autonomy_overrides: dict = field(default_factory=dict)

    @property
    def fleet(self):
        return self.scenario.fleet()

    @property
    def autonomous(self) -> list[str]:
        """The vessels the autonomy pilots (own ships and ``autonomy`` targets)."""
        return [v.vessel_id for v in self.fleet.vessels if v.autonomous]

    @property
    def own(self) -> list[str]:
        """The own ships: autonomous and not targets (the summary's vessels)."""
        return [v.vessel_id for v in self.fleet.vessels if v.autonomous and v.traffic is None]

    @property
    def targets(self) -> list[str]:
        """The target ships."""
        return [v.vessel_id for v in self.fleet.vessels if v.traffic is not None]

    @property
    def ais_range(self) -> dict[str, float] | None:
        """Each own ship's AIS range, m (None: no AIS): the encounters' detection range."""
        return self.scenario.ais_reach()

    @property
    def piloted_traffic(self) -> bool:
        """Whether the traffic service has targets to pilot (keep or route)."""
        return any(v.traffic in ("keep", "route") for v in self.fleet.vessels)

    @property
    def steps(self) -> int:
        """Ticks 0 .. N of a lockstep run: the state at the time limit is judged too."""
        fleet = self.fleet
        limit = min(fleet.time_limit, self.max_time or math.inf)
        return int(math.ceil(limit / fleet.control_dt - 1e-9)) + 1


def participants(names) -> list[str]:
    """The lockstep participants among ``names``, in the registry's order."""
    return [n for n in SERVICES if n in names and SERVICES[n].participant]


def build(name: str, settings: RunSettings, all_names) -> Component:
    """The component of service ``name`` for this run (``all_names``: every service of the
    run, in this process or another, for the clock's participants)."""
    cls = SERVICES[name].load()
    mode = settings.mode
    if name == "world":
        return cls(settings.scenario, mode, settings.max_time)
    if name == "dynamics":
        return cls(None, mode)
    if name == "lidar":
        return cls(mode)
    if name == "autonomy":
        return cls(settings.autonomous, mode, overrides=settings.autonomy_overrides, planner=settings.planner)
    if name == "traffic":
        return cls(mode)
    if name == "recorder":
        from shipsim.common.mcapfile import Recording

        return cls(Recording(settings.record))
    if name == "clock":
        return cls(
            participants(all_names),
            settings.fleet.control_dt,
            steps=settings.steps,
            window=settings.window,
            step_timeout=settings.step_timeout,
            start_timeout=90.0,
        )
    raise ValueError(f"no component for service {name!r}")


class Statistics(Component):
    """Feeds a :class:`~.runstats.RunStats` from the run's messages (an observer only)."""

    name = "statistics"
    delivery = LAST  # an observer: what it is sent goes to the others first

    def __init__(self, vessels: list[str], autonomous: list[str], fleet=None, targets=(), ais_range=None) -> None:
        self.stats = RunStats(vessels, autonomous, fleet, ais_range=ais_range, targets=targets)
        self.vids = vessels

    def start(self, io) -> None:
        io.subscribe(keys.verdict(io.run), Verdict, self._add)
        for vid in self.vids:
            for key, typ in (
                (keys.guidance(io.run, vid), Guidance),
                (keys.state(io.run, vid), VesselState),
                (keys.clearance(io.run, vid), Clearance),
                (keys.contact(io.run, vid), Contact),
                (keys.cmd(io.run, vid), ActuatorCommand),
            ):
                io.subscribe(key, typ, self._add)

    def _add(self, key: str, msg) -> None:
        self.stats.add(msg)


@dataclass
class ComposedResult:
    status: int
    """0 completed, 1 collision, stuck or timeout, 3 a component failed."""
    summary: dict
    clock: dict
    error: str = ""


def run_composed(
    settings: RunSettings, run_id: str, names=None, *, publish: BusConfig | None = None, stop=None, extra=()
) -> ComposedResult:
    """Run ``names`` (default: every composable service the run needs) in this process,
    lockstep, to the run's end; the clock's account and the run's statistics. ``extra``:
    more components (observers), started first."""
    auto = settings.autonomous
    if names is None:
        names = [
            n
            for n in ("recorder", "world", "dynamics", "lidar", "autonomy", "traffic", "clock")
            if (n != "autonomy" or auto)
            and (n != "recorder" or settings.record is not None)
            and (n != "traffic" or settings.piloted_traffic)
        ]
    fleet = settings.fleet
    vids = [v.vessel_id for v in fleet.vessels]
    host = Host(run_id, publish, strict=True, stop=stop)
    stats = Statistics(vids, settings.own, fleet, settings.targets, settings.ais_range)
    clock = None
    try:
        host.add(stats)
        for component in extra:
            host.add(component)
        for name in names:  # the recorder first (it sees everything), the clock last
            component = build(name, settings, names)
            host.add(component)
            if name == "clock":
                clock = component
        t0 = time.perf_counter()
        status = host.serve()
        wall = time.perf_counter() - t0
    finally:
        host.close()
    account = clock.summary() if clock is not None else {"wall_time_s": wall}
    limit = min(fleet.time_limit, settings.max_time or math.inf)
    if host.failure is not None or status == 3:
        outcome, code = "error", 3
    elif stats.stats.end is not None:
        outcome = stats.stats.end.outcome
        code = 0 if outcome == "completed" else 1
    elif stop is not None and stop.is_set():
        outcome, code = "stopped", 130
    else:
        outcome, code = ("timeout", 1) if status == 0 else ("stopped", 130)
    summary = {
        "scenario": fleet.scenario,
        "vessel": ",".join(sorted({v.kind for v in fleet.vessels if v.vessel_id in settings.own})),
        "mode": settings.mode,
        "seed": fleet.seed,
    }
    summary.update(stats.stats.summary(outcome, limit))
    wall = account.get("wall_time_s") or wall
    summary.update(
        wall_time_s=round(wall, 3), real_time_factor=round(summary["sim_time_s"] / wall, 2) if wall > 0 else None
    )
    return ComposedResult(code, summary, account, host.reason if code == 3 else "")
