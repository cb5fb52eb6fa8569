"""Parameter files: TOML with a source, validated by pydantic (vessel models, autonomy).

May touch: the parameter file it is given, tomllib, pydantic.

A parameter file has three tables::

    [source]        # where the numbers come from (free text, required)
    reference = "..."
    [parameters]    # name = value, every name documented with its unit in the model's
    length = 2.0    # parameter class; unknown names are an error
    [assumed]       # names whose values are assumed rather than published, with why
    payload_kg = "10 kg gives the paper's 65 kg total mass"

``--set KEY=VALUE`` overrides (:func:`parse_overrides`) apply on top of the file.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError


class ParamsBase(BaseModel):
    """Common configuration of parameter classes: strict names, finite numbers, immutable."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, use_attribute_docstrings=True)


class ParamsError(ValueError):
    """A parameter file or override that cannot be used; the message says where and why."""


class ParameterSet(BaseModel):
    """A loaded parameter file: the values, their source, and which are assumed."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)
    kind: str
    values: Any
    source: dict[str, str]
    assumed: dict[str, str]
    path: str


def validation_problems(err: ValidationError, path: str, prefix: str = "") -> list[str]:
    """One readable line per problem of a pydantic error: ``path: field.path: what``."""
    lines = []
    for e in err.errors(include_url=False, include_input=False):
        loc = prefix + (".".join(str(p) for p in e["loc"]) or "(file)")
        msg = e["msg"]
        if e["type"] == "missing":
            msg = "required field is missing"
        elif e["type"] == "extra_forbidden":
            msg = "unknown field (check the spelling)"
        lines.append(f"{path}: {loc}: {msg}")
    return lines


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """Turn ``["payload_kg=25", "wake_model=exponential"]`` into a dict (numbers parsed)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParamsError(f"--set {item!r}: expected KEY=VALUE")
        raw = raw.strip()
        try:
            value: Any = int(raw) if raw.lstrip("+-").isdigit() else float(raw)
        except ValueError:
            value = {"true": True, "false": False}.get(raw.lower(), raw)
        out[key] = value
    return out


def load(
    kind: str, params_class: type[ParamsBase], path: Path | str, overrides: dict[str, Any] | None = None
) -> ParameterSet:
    """Load, override and validate the parameter file at ``path`` (for ``kind``).

    Raises
    ------
    ParamsError
        With one line per problem: file, parameter name, what was expected.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParamsError(f"{path}: no such parameter file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParamsError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ParamsError(f"{path}: cannot read ({exc.strerror or exc})") from None
    unknown_tables = set(doc) - {"source", "parameters", "assumed"}
    problems = [f"{path}: unknown table [{t}] (expected source, parameters, assumed)" for t in sorted(unknown_tables)]
    if not isinstance(doc.get("source"), dict) or not doc["source"]:
        problems.append(f"{path}: a [source] table naming where the numbers come from is required")
    values = dict(doc.get("parameters", {}))
    for key, value in (overrides or {}).items():
        if key not in params_class.model_fields:
            problems.append(f"--set {key}: unknown parameter of {kind} (see the parameter file for names)")
        values[key] = value
    assumed = {str(k): str(v) for k, v in doc.get("assumed", {}).items()}
    for name in assumed:
        if name not in params_class.model_fields:
            problems.append(f"{path}: [assumed] names unknown parameter {name!r}")
    try:
        params = params_class.model_validate(values)
    except ValidationError as err:
        problems += validation_problems(err, str(path), "parameters.")
        params = None
    if problems:
        raise ParamsError("\n".join(problems))
    return ParameterSet(
        kind=kind, values=params, source={k: str(v) for k, v in doc["source"].items()}, assumed=assumed, path=str(path)
    )
