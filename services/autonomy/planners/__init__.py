"""Planners by name or import path. A planner turns one LiDAR scan and the goal bearing into a
desired heading (and says why: zones and costs per bearing).

May touch: the planner modules here, and the module a ``package.module:Class`` path names.

The interface (:class:`~.base.Planner`): a class with a ``name`` (an id: letters, digits,
``_`` and ``-``, at most 64), ``__init__(params)`` (the vessel's
:class:`~shipsim.services.autonomy.params.AutonomyParams`) and ``plan(ranges, bearings, psi,
psi_goal) -> Plan``. Built-in planners are listed in :data:`PLANNERS` and selected by name; a
user's own is selected by its import path, ``package.module:Class`` (``--planner`` of
``shipsim run``, ``shipsim batch``, the autonomy service and the gym environment), with no
change here. The safety governor and the heading controller work with any planner.

A planner that needs to know where it is may also define the richer hook
``plan_pose(t, x, y, psi, target, ranges, bearings, psi_goal) -> Plan``: the pilot then calls
it instead of ``plan``, with the time (s), the vessel's own pose (x north, y east in m, psi
rad), its active waypoint ``target`` (x, y m) and the same scan and goal bearing. It is the
autonomy's own state and mission, never the world's geometry. ``map`` (:mod:`.map`) uses it.
"""

from __future__ import annotations

import importlib
import re

from .base import Plan, Planner
from .colreg import ColregPlanner
from .keep import KeepPlanner
from .map import MapPlanner
from .paper import PaperPlanner

PLANNERS: dict[str, type[Planner]] = {
    PaperPlanner.name: PaperPlanner,
    MapPlanner.name: MapPlanner,
    KeepPlanner.name: KeepPlanner,
    ColregPlanner.name: ColregPlanner,
}
_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def resolve(name: str) -> type[Planner]:
    """The planner class of a registered ``name`` or an import path ``package.module:Class``.

    Raises
    ------
    ValueError
        With one line: an unknown name, a module that does not import, a missing class, or a
        class that does not implement the interface.
    """
    if ":" not in name:
        try:
            return PLANNERS[name]
        except KeyError:
            raise ValueError(
                f"unknown planner {name!r}; one of {', '.join(sorted(PLANNERS))}, "
                "or an import path package.module:Class"
            ) from None
    module_name, _, attr = name.partition(":")
    if not module_name or not attr:
        raise ValueError(f"planner {name!r}: an import path is package.module:Class")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # any failure while importing a user's module is that module's
        raise ValueError(
            f"planner {name!r}: cannot import {module_name!r} "
            f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
        ) from None
    cls = module
    for part in attr.split("."):
        cls = getattr(cls, part, None)
        if cls is None:
            raise ValueError(f"planner {name!r}: {module_name!r} has no {attr!r}")
    if not isinstance(cls, type) or not callable(getattr(cls, "plan", None)):
        raise ValueError(
            f"planner {name!r}: {attr!r} is not a class with a plan(ranges, bearings, psi, psi_goal) method"
        )
    pname = getattr(cls, "name", None)
    if not isinstance(pname, str) or not _NAME.match(pname):
        raise ValueError(
            f"planner {name!r}: its 'name' attribute must be an id (letters, digits, _ and -, "
            f"at most 64), got {pname!r:.40}"
        )
    return cls


def make(name: str, params) -> Planner:
    """The planner ``name`` (registered, or ``package.module:Class``) with its parameters."""
    return resolve(name)(params)


__all__ = ["PLANNERS", "Plan", "Planner", "make", "resolve"]
