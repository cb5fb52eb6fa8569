"""Planners by name. A planner turns one LiDAR scan and the goal bearing into a desired
heading (and says why: zones and costs per bearing).

To add one: write a module here with a class that has ``name``, ``__init__(params)`` and
``plan(ranges, bearings, psi, psi_goal) -> Plan``, and list it in :data:`PLANNERS`; the
service selects it with ``--planner NAME`` without other changes.
"""

from __future__ import annotations

from .base import Plan, Planner
from .paper import PaperPlanner

PLANNERS: dict[str, type[Planner]] = {PaperPlanner.name: PaperPlanner}


def make(name: str, params) -> Planner:
    """The planner called ``name`` with its parameters."""
    try:
        return PLANNERS[name](params)
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; one of {', '.join(sorted(PLANNERS))}") from None


__all__ = ["PLANNERS", "Plan", "Planner", "make"]
