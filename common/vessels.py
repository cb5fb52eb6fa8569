"""The vessel kinds: one registry that dynamics, world, autonomy, LiDAR, the CLI and gym read.

May touch: the vessel kinds' parameter files (read, for the hull size), importlib (a kind's
model module is imported only when :meth:`VesselKind.model_module` is called, so the world and
the LiDAR never import the dynamics). No Zenoh, no clock.

A kind is one :class:`VesselKind` entry: its model module (an import path), its dynamics
parameter file, its actuators (one of the wire's actuator messages, :data:`ACTUATORS`), its
autonomy parameter file (or None: not autonomous), a one-line description. The hull's length
and beam are read from the parameter file (``length`` and ``beam``), so they cannot drift
apart from the model. Adding a kind is one :func:`register` call (or one entry below) plus
its model module and its parameter file; docs/howto/vessel-model.md shows the module's
interface.

The built-in kinds (paper Tables 1 and 2; Yasukawa & Yoshimura 2015 for KVLCC2):

- ``onrt``: ONR Tumblehome, 4-DOF MMG, rudder and shaft, autonomous (paper).
- ``otter``: Otter USV, Fossen 6-DOF, two shafts, autonomous (paper).
- ``kvlcc2``: KVLCC2 tanker model, 3-DOF MMG, rudder and shaft, not autonomous.
"""

from __future__ import annotations

import importlib
import importlib.util
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import Literal

__all__ = ["ACTUATORS", "KINDS", "VesselKind", "autonomous_names", "get", "names", "register"]

#: Actuator kinds (the ``kind`` tag of the wire's ``Actuators`` messages) -> their fields, in
#: the order of the model's input vector and of state ``x[12:14]``.
ACTUATORS: dict[str, tuple[str, str]] = {
    "rudder_shaft": ("rudder_angle", "shaft_speed"),
    "twin_shaft": ("shaft_speed_port", "shaft_speed_starboard"),
}


def _package_file(package: str, relative: str) -> Path:
    """A data file of a shipsim package, located without importing the package."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(f"package {package} not found")
    return Path(list(spec.submodule_search_locations)[0]) / relative


@cache
def _hull(path: Path) -> tuple[float, float]:
    try:
        values = tomllib.loads(Path(path).read_text()).get("parameters", {})
        return float(values["length"]), float(values["beam"])
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: the parameter file must give the hull's length and beam, m ({exc!r})") from None


@dataclass(frozen=True)
class VesselKind:
    """One vessel kind.

    Parameters
    ----------
    name : str
        The kind's name on the wire (``VesselState.kind``) and in scenario files.
    model : str
        Import path of the model module (interface: docs/howto/vessel-model.md).
    params : Path
        Its built-in dynamics parameter file (format: :mod:`shipsim.common.paramfile`).
    actuator : {"rudder_shaft", "twin_shaft"}
        Its actuator message kind (fields: :data:`ACTUATORS`).
    autonomy : Path or None
        Its autonomy parameter file; None: the autonomy service cannot pilot it.
    description : str
        One line for ``--help`` and the documentation.
    governor : Path or None
        Its safety-governor parameter file (stopping and turning measured on its model);
        None: the governor cannot run for it (its autonomy must say ``governor = false``).
    """

    name: str
    model: str
    params: Path
    actuator: Literal["rudder_shaft", "twin_shaft"]
    autonomy: Path | None
    description: str
    governor: Path | None = None

    def __post_init__(self) -> None:
        if self.actuator not in ACTUATORS:
            raise ValueError(
                f"vessel kind {self.name!r}: actuator {self.actuator!r} is not one of {', '.join(ACTUATORS)}"
            )
        if not self.name.isidentifier() or not self.name.islower():
            raise ValueError(f"vessel kind name {self.name!r} must be a lower-case identifier")

    @property
    def fields(self) -> tuple[str, str]:
        """The actuator field names (command and actual-state names)."""
        return ACTUATORS[self.actuator]

    @property
    def autonomous(self) -> bool:
        """True if the autonomy service has parameters for it."""
        return self.autonomy is not None

    @property
    def length(self) -> float:
        """Hull length over all, m (the parameter file's ``length``)."""
        return _hull(self.params)[0]

    @property
    def beam(self) -> float:
        """Hull beam, m (the parameter file's ``beam``)."""
        return _hull(self.params)[1]

    def model_module(self) -> ModuleType:
        """The model module, imported now (first use)."""
        return importlib.import_module(self.model)


#: name -> kind, in registration order.
KINDS: dict[str, VesselKind] = {}


def register(kind: VesselKind) -> VesselKind:
    """Add a kind to the registry; a name may be registered once."""
    if kind.name in KINDS:
        raise ValueError(f"vessel kind {kind.name!r} is already registered")
    KINDS[kind.name] = kind
    return kind


def get(name: str) -> VesselKind:
    """The kind called ``name``; ``ValueError`` with the known names otherwise."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown vessel kind {name!r}; one of {', '.join(KINDS)}") from None


def names() -> tuple[str, ...]:
    """Every registered kind's name."""
    return tuple(KINDS)


def autonomous_names() -> tuple[str, ...]:
    """The kinds the autonomy service can pilot."""
    return tuple(k.name for k in KINDS.values() if k.autonomous)


_DYN, _AUT = "shipsim.services.dynamics", "shipsim.services.autonomy"
register(
    VesselKind(
        "onrt",
        f"{_DYN}.mmg",
        _package_file(_DYN, "data/onrt.toml"),
        "rudder_shaft",
        _package_file(_AUT, "data/paper_onrt.toml"),
        "ONR Tumblehome model 1/48.935, 4-DOF MMG (paper Table 1)",
        _package_file(_AUT, "data/governor_onrt.toml"),
    )
)
register(
    VesselKind(
        "otter",
        f"{_DYN}.otter",
        _package_file(_DYN, "data/otter.toml"),
        "twin_shaft",
        _package_file(_AUT, "data/paper_otter.toml"),
        "Otter USV, Fossen 6-DOF, two propellers (paper Table 2)",
        _package_file(_AUT, "data/governor_otter.toml"),
    )
)
register(
    VesselKind(
        "kvlcc2",
        f"{_DYN}.mmg",
        _package_file(_DYN, "data/kvlcc2.toml"),
        "rudder_shaft",
        None,
        "KVLCC2 tanker model 1/45.7, 3-DOF MMG (Yasukawa & Yoshimura 2015); not autonomous",
    )
)
