"""Plausible stamps in realtime: a message that decodes but lies about its time is rejected.

May touch: the message types (pure; the wall clock is handed in).

In realtime every stamp derives from the dynamics' simulation time, which runs with the
wall clock. A subscriber keeps, per key (one publisher per key), the last stamp it
accepted, and the run's clock: the wall time since the run began where the launcher says
when that was (``SHIPSIM_RUN_ORIGIN``, the epoch seconds every process of a realtime run is
given; every stamp is at most that), else the newest accepted stamp plus the wall time since
it came. A message is rejected when its stamp

- goes backward for its key by more than :data:`BACKWARD_S`, or
- lies ahead of the run's clock by more than :data:`AHEAD_S`.

One hostile message can then neither end a run (a state stamped 1e6 s is not the time
limit) nor hold its key: with the run's origin known a stamp ahead of the run cannot even be
the first of its key; without it the first message of a key sets where it starts, and a key
whose every message is rejected as going backward for :data:`RECOVER_S` of wall time starts
again from the next one (a lie that came first, or a publisher that restarted from an
earlier time without resuming), and says so.
"""

from __future__ import annotations

import math
import os

from .messages import ActuatorCommand, Clearance, Contact, Guidance, LidarScan, SetPoint, Verdict, VesselState

#: The messages whose stamps run with the simulation (one publisher per key): the guarded ones.
TIME_SERIES = (VesselState, ActuatorCommand, LidarScan, Guidance, SetPoint, Clearance, Contact, Verdict)

#: How far a stamp may lie ahead of the run's clock, s (wall-clock jitter and a restarted
#: publisher resuming from the world's last state stay well within it).
AHEAD_S = 5.0
#: How far a stamp may go backward for its key, s (a repeated message, rounding).
BACKWARD_S = 1e-6
#: After this long with only backward stamps on a key, the key starts again, s.
RECOVER_S = 5.0


#: The environment variable a launcher gives every process of a realtime run: the epoch
#: seconds at which the run began.
ORIGIN_ENV = "SHIPSIM_RUN_ORIGIN"


def run_origin() -> float | None:
    """The run's origin from :data:`ORIGIN_ENV`, or None (not started by a launcher)."""
    try:
        value = float(os.environ.get(ORIGIN_ENV, ""))
    except ValueError:
        return None
    return value if math.isfinite(value) else None


class StampGuard:
    """Per-key stamp plausibility of one subscriber (see the module docstring)."""

    def __init__(
        self,
        ahead: float = AHEAD_S,
        backward: float = BACKWARD_S,
        recover: float = RECOVER_S,
        origin: float | None = None,
    ) -> None:
        self.ahead, self.backward, self.recover = ahead, backward, recover
        #: Wall time (epoch s) at which the run began, when known: its clock is then wall - origin.
        self.origin = origin
        self._last: dict[str, float] = {}
        self._refused_since: dict[str, float] = {}
        self._clock: tuple[float, float] | None = None  # (newest accepted stamp, wall time it came)
        #: Keys that started again after a run of backward stamps (for the log).
        self.restarted: list[str] = []

    def now(self, wall: float) -> float | None:
        """The run's clock as this subscriber sees it, s (None before any stamp)."""
        if self.origin is not None:
            return wall - self.origin
        if self._clock is None:
            return None
        stamp, at = self._clock
        return stamp + max(0.0, wall - at)

    def check(self, key: str, stamp: float, wall: float) -> str | None:
        """None if ``stamp`` (s) on ``key`` is plausible at wall time ``wall`` (epoch s;
        accepted and remembered), else the reason it is rejected."""
        if not math.isfinite(stamp):
            return f"stamp {stamp!r} is not finite"
        clock = self.now(wall)
        if clock is not None and stamp > clock + self.ahead:
            return f"stamp {stamp:.6g} s lies {stamp - clock:.3g} s ahead of the run's clock ({clock:.3f} s)"
        last = self._last.get(key)
        if last is not None and stamp < last - self.backward:
            since = self._refused_since.setdefault(key, wall)
            if wall - since < self.recover:
                return f"stamp {stamp:.6g} s goes back from {last:.6g} s on its key"
            self.restarted.append(key)  # only backward for a while: the key starts again,
            self._clock = None  # and the run's clock with it (it may have been set by the lie)
        self._refused_since.pop(key, None)
        self._last[key] = stamp
        if self._clock is None or stamp >= self._clock[0]:
            self._clock = (stamp, wall)
        return None
