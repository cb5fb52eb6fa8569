"""The vessel models' parameter files (the registry names each kind's; format in
:mod:`shipsim.common.paramfile`).

May touch: the built-in parameter files, or a file the user names; the vessel registry.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from shipsim.common import vessels
from shipsim.common.paramfile import ParameterSet, ParamsBase, ParamsError, parse_overrides, tomllib
from shipsim.common.paramfile import load as _load

DATA = Path(__file__).parent / "data"

__all__ = ["DATA", "ParameterSet", "ParamsBase", "ParamsError", "builtin_path", "load", "parse_overrides", "tomllib"]


def builtin_path(kind: str) -> Path:
    """Path of the built-in parameter file of a vessel kind (its registry entry's)."""
    try:
        return vessels.get(kind).params
    except ValueError as exc:
        raise ParamsError(str(exc)) from None


def load(
    kind: str, params_class: type[ParamsBase], path: Path | str | None = None, overrides: dict[str, Any] | None = None
) -> ParameterSet:
    """Load the built-in file of ``kind`` (or ``path``), with overrides, validated."""
    return _load(kind, params_class, path or builtin_path(kind), overrides)
