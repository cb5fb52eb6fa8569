"""Every Zenoh key expression of shipsim, built from a run id and a vessel or service id.

May touch: nothing but strings. This is the only place a key is spelled out; services call
these functions and never format keys themselves. :data:`KEYS` lists every key with its
message type, producers and consumers: ``shipsim keys`` prints it and the documentation
site's key tables are generated from it (:func:`markdown_table`, called by docs/gen/ when the
site is built).

All keys live under ``shipsim/<run>/`` so several runs share one Zenoh network. Ids match
``[A-Za-z0-9_-]+`` (at most 64 characters): an id can never carry a Zenoh wildcard (``*``,
``**``), a ``/``, a ``$`` or ``?``, so no id can widen a key to other runs or vessels.
"""

from __future__ import annotations

import functools

import re
from dataclasses import dataclass

ROOT = "shipsim"
ID_PATTERN = r"^[A-Za-z0-9_-]{1,64}$"
_ID_RE = re.compile(r"[A-Za-z0-9_-]{1,64}")


class InvalidIdError(ValueError):
    """An id that does not match ``[A-Za-z0-9_-]{1,64}``."""


def check_id(value: str, what: str = "id") -> str:
    """Return ``value`` if it is a valid run, vessel or service id, else raise.

    Raises
    ------
    InvalidIdError
        If ``value`` is not a str matching ``[A-Za-z0-9_-]{1,64}``.
    """
    if not isinstance(value, str) or not _ID_RE.fullmatch(value):
        raise InvalidIdError(f"{what} {value!r:.80} is invalid: use 1-64 characters from A-Z a-z 0-9 _ -")
    return value


def run_prefix(run: str) -> str:
    """``shipsim/<run>``: the namespace of one run."""
    return f"{ROOT}/{check_id(run, 'run id')}"


def run_all(run: str) -> str:
    """``shipsim/<run>/**``: every key of a run (recorder, viewer)."""
    return f"{run_prefix(run)}/**"


def _vessel(run: str, vid: str, topic: str) -> str:
    return f"{run_prefix(run)}/vessel/{check_id(vid, 'vessel id')}/{topic}"


def _vessel_any(run: str, topic: str) -> str:
    return f"{run_prefix(run)}/vessel/*/{topic}"


def state(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/state``: VesselState, dynamics -> all."""
    return _vessel(run, vid, "state")


def cmd(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/cmd``: ActuatorCommand, autonomy (or joystick, hardware) -> dynamics."""
    return _vessel(run, vid, "cmd")


def scan(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/scan``: LidarScan, lidar (or a real driver) -> autonomy."""
    return _vessel(run, vid, "scan")


def guidance(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/guidance``: Guidance, autonomy -> viewer, recorder."""
    return _vessel(run, vid, "guidance")


def setpoint(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/setpoint``: speed and yaw-rate set-points (SetPoint)."""
    return _vessel(run, vid, "setpoint")


def clearance(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/clearance``: Clearance, world -> all."""
    return _vessel(run, vid, "clearance")


def contact(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/contact``: Contact events, world -> all."""
    return _vessel(run, vid, "contact")


def ais(run: str, vid: str) -> str:
    """``shipsim/<run>/vessel/<vid>/ais``: AisReport of the other vessels as vessel <vid>
    receives them, world -> autonomy."""
    return _vessel(run, vid, "ais")


def any_vessel(run: str, topic: str) -> str:
    """``shipsim/<run>/vessel/*/<topic>``: one topic of every vessel (e.g. all states)."""
    if topic not in VESSEL_TOPICS:
        raise ValueError(f"unknown vessel topic {topic!r}; one of {VESSEL_TOPICS}")
    return _vessel_any(run, topic)


def geometry(run: str) -> str:
    """``shipsim/<run>/world/geometry``: WorldGeometry, world queryable (and published once)."""
    return f"{run_prefix(run)}/world/geometry"


def fleet(run: str) -> str:
    """``shipsim/<run>/world/fleet``: Fleet (vessels, start states, sensors), world queryable."""
    return f"{run_prefix(run)}/world/fleet"


def mission(run: str, vid: str) -> str:
    """``shipsim/<run>/mission/<vid>``: Mission of one vessel, world -> autonomy."""
    return f"{run_prefix(run)}/mission/{check_id(vid, 'vessel id')}"


def verdict(run: str) -> str:
    """``shipsim/<run>/world/verdict``: Verdict of every step, world -> dynamics, clock, all."""
    return f"{run_prefix(run)}/world/verdict"


def served_any(run: str) -> tuple[str, ...]:
    """The keys the world serves (queryable, published once at start): geometry, fleet and
    every mission. A late subscriber (or one whose first sample raced the publisher's
    discovery) gets them by querying these."""
    return geometry(run), fleet(run), f"{run_prefix(run)}/mission/*"


def tick(run: str) -> str:
    """``shipsim/<run>/clock/tick``: Tick, clock -> lockstep participants."""
    return f"{run_prefix(run)}/clock/tick"


def done(run: str, service: str) -> str:
    """``shipsim/<run>/clock/done/<svc>``: StepDone, one participant -> clock."""
    return f"{run_prefix(run)}/clock/done/{check_id(service, 'service name')}"


def done_any(run: str) -> str:
    """``shipsim/<run>/clock/done/*``: StepDone of every participant (the clock listens here)."""
    return f"{run_prefix(run)}/clock/done/*"


def health(run: str, service: str) -> str:
    """``shipsim/<run>/svc/<name>/health``: Health queryable of one service."""
    return f"{run_prefix(run)}/svc/{check_id(service, 'service name')}/health"


def alive(run: str, service: str) -> str:
    """``shipsim/<run>/svc/<name>/alive``: liveliness token of one service."""
    return f"{run_prefix(run)}/svc/{check_id(service, 'service name')}/alive"


def alive_any(run: str) -> str:
    """``shipsim/<run>/svc/*/alive``: liveliness of every service of a run."""
    return f"{run_prefix(run)}/svc/*/alive"


def health_any(run: str) -> str:
    """``shipsim/<run>/svc/*/health``: query the health of every service at once."""
    return f"{run_prefix(run)}/svc/*/health"


def service_of_alive_key(key: str) -> str | None:
    """The service name in a liveliness key ``shipsim/<run>/svc/<name>/alive``, else None."""
    parts = key.split("/")
    if len(parts) == 5 and parts[0] == ROOT and parts[2] == "svc" and parts[4] == "alive":
        return parts[3]
    return None


def vessel_of_key(key: str) -> str | None:
    """The vessel id in ``shipsim/<run>/vessel/<vid>/<topic>``, else None."""
    parts = key.split("/")
    if len(parts) == 5 and parts[0] == ROOT and parts[2] == "vessel":
        return parts[3]
    return None


@functools.lru_cache(maxsize=4096)  # a run has few keys, and every delivery asks
@functools.lru_cache(maxsize=4096)  # asked for every message received: a run has few keys
def owner_of_key(key: str) -> tuple[str, str] | None:
    """Whose key this is: ``("vessel", vid)`` for ``vessel/<vid>/<topic>`` and
    ``mission/<vid>``, ``("service", name)`` for ``svc/<name>/<x>`` and ``clock/done/<name>``,
    None for the others (a message on an owned key must name the same owner)."""
    parts = key.split("/")
    if len(parts) < 4 or parts[0] != ROOT:
        return None
    if (parts[2] == "vessel" and len(parts) == 5) or (parts[2] == "mission" and len(parts) == 4):
        return "vessel", parts[3]
    if parts[2] == "svc" and len(parts) == 5:
        return "service", parts[3]
    if parts[2:4] == ["clock", "done"] and len(parts) == 5:
        return "service", parts[4]
    return None


def service_of_done_key(key: str) -> str | None:
    """The service name in ``shipsim/<run>/clock/done/<svc>``, else None."""
    parts = key.split("/")
    if len(parts) == 5 and parts[0] == ROOT and parts[2:4] == ["clock", "done"]:
        return parts[4]
    return None


# --------------------------------------------------------------------------- the table of keys


@dataclass(frozen=True)
class KeySpec:
    """One key of shipsim: its shape under ``shipsim/<run>/``, what travels on it, who puts it
    and who takes it.

    Attributes
    ----------
    builder : str
        The function of this module that builds the key (``state``, ``cmd``, ...).
    pattern : str
        The key after ``shipsim/<run>/``, with ``{vid}`` (a vessel id) or ``{svc}`` (a
        service name) where an id goes.
    message : str or None
        The message type's name in :mod:`shipsim.common.messages`; None for a liveliness token.
    producers, consumers : str
        Who puts (or answers, or declares) it, and who listens (or asks).
    note : str
        How it is served, when that is more than a put (queryable, published once).
    """

    builder: str
    pattern: str
    message: str | None
    producers: str
    consumers: str
    note: str = ""

    def key(self, run: str | None = None, vid: str | None = None, svc: str | None = None) -> str:
        """The key filled in; an id not given shows as ``<run>``, ``<vid>`` or ``<svc>``.

        Raises
        ------
        InvalidIdError
            If an id given is not a valid id (an empty string included).
        """
        fill = {
            "vid": "<vid>" if vid is None else check_id(vid, "vessel id"),
            "svc": "<svc>" if svc is None else check_id(svc, "service name"),
        }
        head = f"{ROOT}/<run>" if run is None else run_prefix(run)
        return f"{head}/{self.pattern.format(**fill)}"

    @property
    def description(self) -> str:
        """``Message: producers -> consumers`` (and the note): one line of ``shipsim keys``."""
        text = f"{self.message or 'liveliness token'}: {self.producers} -> {self.consumers}"
        return f"{text}; {self.note}" if self.note else text


KEYS: tuple[KeySpec, ...] = (
    KeySpec(
        "state",
        "vessel/{vid}/state",
        "VesselState",
        "dynamics",
        "all",
        "the world answers queries with the last one (a restarted dynamics resumes from it)",
    ),
    KeySpec("cmd", "vessel/{vid}/cmd", "ActuatorCommand", "autonomy (or a joystick, hardware)", "dynamics"),
    KeySpec("scan", "vessel/{vid}/scan", "LidarScan", "lidar (or a real driver)", "autonomy"),
    KeySpec(
        "guidance",
        "vessel/{vid}/guidance",
        "Guidance",
        "autonomy",
        "viewer, recorder, supervisor",
        "realtime: the world answers queries with the last one (a restarted autonomy resumes from it)",
    ),
    KeySpec(
        "setpoint",
        "vessel/{vid}/setpoint",
        "SetPoint",
        "ros2 (a ROS 2 node's cmd_vel), any controller",
        "autonomy in set-point mode",
        "realtime; the autonomy holds the last one for a timeout, then stops",
    ),
    KeySpec("clearance", "vessel/{vid}/clearance", "Clearance", "world", "all"),
    KeySpec("contact", "vessel/{vid}/contact", "Contact", "world", "all", "contact events (begin, end)"),
    KeySpec(
        "ais",
        "vessel/{vid}/ais",
        "AisReport",
        "world",
        "autonomy (may), recorder",
        "the other vessels' AIS reports as <vid> receives them: class-A intervals, AIS range, noise, dropout",
    ),
    KeySpec(
        "geometry",
        "world/geometry",
        "WorldGeometry",
        "world",
        "lidar, viewer, recorder",
        "queryable (and published once)",
    ),
    KeySpec(
        "fleet",
        "world/fleet",
        "Fleet",
        "world",
        "all",
        "vessels, start states, sensors; queryable (and published once)",
    ),
    KeySpec(
        "verdict",
        "world/verdict",
        "Verdict",
        "world",
        "dynamics, clock, supervisor, all",
        "one per step: the run goes on or ends here (collision, completed, stuck, timeout)",
    ),
    KeySpec("mission", "mission/{vid}", "Mission", "world", "autonomy", "queryable (and published once)"),
    KeySpec("tick", "clock/tick", "Tick", "clock", "lockstep participants"),
    KeySpec("done", "clock/done/{svc}", "StepDone", "participant", "clock"),
    KeySpec(
        "health",
        "svc/{svc}/health",
        "Health",
        "every service",
        "anyone asking (shipsim status, the clock)",
        "queryable",
    ),
    KeySpec(
        "alive",
        "svc/{svc}/alive",
        None,
        "every service",
        "supervisor, shipsim up, the clock",
        "declared once the service is ready",
    ),
)
"""Every key of shipsim, in the order the documentation shows them."""

VESSEL_TOPICS: tuple[str, ...] = tuple(s.pattern.split("/")[2] for s in KEYS if s.pattern.startswith("vessel/"))
"""The topics under ``vessel/<vid>/``: state, cmd, scan, guidance, setpoint, clearance, contact."""


def spec_of(key: str) -> KeySpec | None:
    """The entry of :data:`KEYS` that a concrete key (``shipsim/r1/vessel/v1/state``) is an
    instance of, or None: which message travels on it, who puts it."""
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != ROOT or not _ID_RE.fullmatch(parts[1]):
        return None
    for spec in KEYS:
        pattern = spec.pattern.split("/")
        if len(pattern) == len(parts) - 2 and all(
            p == c or (p in ("{vid}", "{svc}") and _ID_RE.fullmatch(c)) for p, c in zip(pattern, parts[2:])
        ):
            return spec
    return None


def table(run: str | None = None, vid: str | None = None, svc: str | None = None) -> list[tuple[str, str]]:
    """``(key, description)`` for every key of :data:`KEYS`, filled in with the ids given
    (``<run>``, ``<vid>``, ``<svc>`` where not); the rows of ``shipsim keys``.

    Raises
    ------
    InvalidIdError
        If an id given is invalid (an empty string included).
    """
    return [(spec.key(run, vid, svc), spec.description) for spec in KEYS]


def markdown_table() -> str:
    """The "Key expressions" table of the documentation site (Markdown), generated from :data:`KEYS`."""
    rows = ["| key | message | from | to | notes |", "|---|---|---|---|---|"]
    for spec in KEYS:
        message = spec.message or "(liveliness token)"
        rows.append(f"| `{spec.key()}` | {message} | {spec.producers} | {spec.consumers} | {spec.note} |")
    return "\n".join(rows) + "\n"
