"""The referee: whether a run goes on after a step, and if not, why.

May touch: the mission progress rule. Pure: no Zenoh, no clock.

A run ends at the first step in which, in this order of precedence:
1. a contact begins (any vessel: ``collision``);
2. every autonomous vessel has completed its mission (``completed``; the targets are
   reached as :class:`~shipsim.common.mission.MissionProgress` says, the rule the autonomy
   steers by);
3. the simulated time reaches the time limit (``timeout``).
Once ended, the verdict stays what it was.
"""

from __future__ import annotations

from dataclasses import dataclass

from shipsim.common.messages import Mission
from shipsim.common.mission import MissionProgress

#: Tolerance of the time-limit test, s (step times are k * dt in floating point).
TIME_EPS = 1e-9


@dataclass(frozen=True)
class Call:
    """A verdict: ``running``, or how the run ended."""

    outcome: str
    vessel_id: str = ""
    reason: str = ""


RUNNING = Call("running")


class Referee:
    """Parameters: the missions of the autonomous vessels (vessel id -> Mission) and the
    time limit, s."""

    def __init__(self, missions: dict[str, Mission], time_limit: float) -> None:
        self.progress = {vid: MissionProgress.of(m) for vid, m in missions.items()}
        self.time_limit = float(time_limit)
        self.call = RUNNING

    @property
    def reached(self) -> int:
        """Targets reached so far, every autonomous vessel together."""
        return sum(p.index for p in self.progress.values())

    def judge(self, t: float, positions: dict[str, tuple[float, float]], contacts: list[tuple[str, str]]) -> Call:
        """The verdict after the step at time ``t`` (s) with these vessel positions (vessel
        id -> (x, y), m; in realtime only the vessel just judged) and the contacts that
        began in it (vessel id, what it touched)."""
        for vid, (x, y) in positions.items():
            if vid in self.progress:
                self.progress[vid].update(x, y)
        if self.call.outcome != "running":
            return self.call
        if contacts:
            vid, other = contacts[0]
            self.call = Call("collision", vid, f"t = {t:.2f} s: {vid} in contact with {other}")
        elif self.progress and all(p.complete for p in self.progress.values()):
            only = next(iter(self.progress)) if len(self.progress) == 1 else ""
            self.call = Call("completed", only, f"t = {t:.2f} s: every mission complete")
        elif t >= self.time_limit - TIME_EPS:
            self.call = Call("timeout", "", f"time limit {self.time_limit:g} s reached")
        return self.call
