"""Hypothesis strategies for every message, derived from the models' own annotations.

Deriving them (rather than writing one per message) means a new message or field is
covered by the round-trip tests the moment it is added to ``messages.MESSAGES``.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Annotated, Any, Literal, Union

import annotated_types as at
import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from shipsim.common.arrays import WIRE_DTYPES, ArraySpec
from shipsim.common.keys import ID_PATTERN


def _bounds(meta: list) -> dict:
    b: dict[str, Any] = {}
    for m in meta:
        if isinstance(m, at.Ge):
            b["min_value"] = m.ge
        elif isinstance(m, at.Gt):
            b["min_value"], b["exclude_min"] = m.gt, True
        elif isinstance(m, at.Le):
            b["max_value"] = m.le
        elif isinstance(m, at.Lt):
            b["max_value"], b["exclude_max"] = m.lt, True
        elif isinstance(m, at.MaxLen):
            b["max_len"] = m.max_length
        elif hasattr(m, "pattern") and getattr(m, "pattern", None):
            b["pattern"] = m.pattern
        elif hasattr(m, "max_length") and getattr(m, "max_length", None):
            b["max_len"] = m.max_length
        elif isinstance(m, FieldInfo):
            b.update(_bounds(m.metadata))
            if m.discriminator:
                b["discriminator"] = m.discriminator
    return b


def _array(spec: ArraySpec) -> st.SearchStrategy:
    def shapes(draw_sizes):
        return tuple(n if n is not None else s for n, s in zip(spec.shape, draw_sizes))

    sizes = st.tuples(*[st.integers(spec.min_elements, 12) for _ in spec.shape]).map(shapes)

    def build(dtype_s: str):
        dtype = WIRE_DTYPES[dtype_s]
        if dtype.kind == "f":
            bound = {} if spec.max_abs is None else dict(min_value=-spec.max_abs, max_value=spec.max_abs)
            elems = st.floats(allow_nan=False, allow_infinity=spec.allow_inf, width=dtype.itemsize * 8, **bound)
        else:
            info = np.iinfo(dtype)
            elems = st.integers(int(info.min), int(info.max))
        return hnp.arrays(dtype, sizes, elements=elems)

    return st.sampled_from(spec.dtypes).flatmap(build)


def strategy_for(annotation: Any, meta: list | None = None) -> st.SearchStrategy:
    """A strategy producing valid Python values for one field annotation."""
    meta = list(meta or [])
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        base, *extra = typing.get_args(annotation)
        return strategy_for(base, meta + list(extra))
    specs = [m for m in meta if isinstance(m, ArraySpec)]
    if specs:
        return _array(specs[0])
    b = _bounds(meta)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return model_strategy(annotation)
    if origin is Literal:
        return st.sampled_from(typing.get_args(annotation))
    if origin in (Union, types.UnionType):
        return st.one_of([strategy_for(a, meta) for a in typing.get_args(annotation)])  # bounds hold for each
    if origin is list:
        (item,) = typing.get_args(annotation)
        return st.lists(strategy_for(item), max_size=min(b.get("max_len", 4), 4))
    if origin is dict:
        k, v = typing.get_args(annotation)
        return st.dictionaries(strategy_for(k), strategy_for(v), max_size=min(b.get("max_len", 4), 4))
    if annotation is type(None):
        return st.none()
    if annotation is bool:
        return st.booleans()
    if annotation is int:
        return st.integers(b.get("min_value", -(2**63)), b.get("max_value", 2**63 - 1))
    if annotation is float:
        lo, hi = b.get("min_value"), b.get("max_value")
        inf_ok = any(isinstance(m, FieldInfo) and m._attributes_set.get("allow_inf_nan") for m in meta)
        return st.floats(
            min_value=lo,
            max_value=hi,
            exclude_min=b.get("exclude_min", False),
            exclude_max=b.get("exclude_max", False),
            allow_nan=False,
            allow_infinity=bool(inf_ok) and (hi is None or math.isinf(hi)),
        )
    if annotation is str:
        if "pattern" in b:
            return st.from_regex(b["pattern"], fullmatch=True)
        return st.text(max_size=min(b.get("max_len", 40), 40))
    raise NotImplementedError(f"no strategy for {annotation!r}")


def model_strategy(model: type[BaseModel]) -> st.SearchStrategy:
    """Instances of ``model`` with every field drawn from its annotation."""
    fields = {}
    for name, info in model.model_fields.items():
        fields[name] = strategy_for(info.annotation, [info, *info.metadata])
    if model.__name__ == "Tick":  # a window ends at or after its first step: drawn as its length
        fields["through"] = st.one_of(st.none(), st.integers(0, 49))
        return st.fixed_dictionaries(fields).map(
            lambda kw: model(
                **kw | {"through": None if kw["through"] is None else min(kw["step"] + kw["through"], 2**63 - 1)}
            )
        )
    return st.fixed_dictionaries(fields).map(lambda kw: model(**kw))


ID = st.from_regex(ID_PATTERN, fullmatch=True)
