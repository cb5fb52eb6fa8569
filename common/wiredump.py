"""A message's wire map without pydantic's serializer: what ``model_dump(mode="python")`` gives, faster.

May touch: the message models and their array fields. No Zenoh, no files, no msgpack.

A validated message holds, in its ``__dict__``, exactly the values pydantic's serializer
writes for its scalar fields (validation already made an int given for a float a float);
its arrays go out as :func:`~.arrays.to_wire` maps and its nested models as their own maps.
So for a model whose fields are all scalars, arrays and nested such models, the wire map
is built from ``__dict__`` directly, in field order, at a fraction of the serializer's cost
(the codec calls this for every message it encodes). A model with a custom serializer
states what it changes in ``wire_trim(out) -> out`` (used by its pydantic serializer too, so
both paths agree); a model with a list, dict or set field (the world's geometry, the fleet,
health) goes through pydantic (:func:`dumper` returns None). ``tests/test_codec.py``
checks that both paths give the same bytes for every message type.
"""

from __future__ import annotations

import typing
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel

from .arrays import ArraySpec, to_wire

_SCALAR, _ARRAY, _MODEL = 0, 1, 2
_CONTAINERS = (list, dict, set, frozenset, tuple)


def _kind(annotation: Any, metadata: list) -> int | None:
    """How a field goes on the wire: scalar, array, nested model; None: through pydantic."""
    if any(isinstance(m, ArraySpec) for m in metadata):
        return _ARRAY
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        base, *extra = typing.get_args(annotation)
        return _kind(base, metadata + list(extra))
    if origin is Literal:
        return _SCALAR
    if annotation in _CONTAINERS or typing.get_origin(annotation) in _CONTAINERS:
        return None
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return _MODEL if _plan(annotation) is not None else None
    kinds = {_kind(a, []) for a in typing.get_args(annotation) if a is not type(None)}
    if None in kinds or len(kinds) > 1:
        return None
    return kinds.pop() if kinds else _SCALAR


def _custom_serializer(model: type[BaseModel]) -> bool:
    return bool(model.__pydantic_decorators__.model_serializers)


_PLANS: dict[type, tuple | None] = {}


def _plan(model: type[BaseModel]) -> tuple | None:
    """(((field, kind), ...), its ``wire_trim`` or None) of a model, or None where pydantic
    must do it."""
    if model in _PLANS:
        return _PLANS[model]
    _PLANS[model] = None  # (a model that contains itself goes through pydantic)
    fields = tuple((name, _kind(f.annotation, list(f.metadata))) for name, f in model.model_fields.items())
    trim = getattr(model, "wire_trim", None)  # (the class's function: looked up once, not per message)
    plan = (fields, trim)
    if any(kind is None for _, kind in fields) or (_custom_serializer(model) and trim is None):
        plan = None
    _PLANS[model] = plan
    return plan


def _dump(message: BaseModel, plan: tuple, out: dict) -> dict:
    fields, trim = plan
    d = message.__dict__
    for name, kind in fields:
        value = d[name]
        if kind == _SCALAR:
            out[name] = value
        elif kind == _ARRAY:
            out[name] = to_wire(value)
        else:
            out[name] = None if value is None else _dump(value, _PLANS[type(value)], {})
    return out if trim is None else trim(message, out)


def dumper(model: type[BaseModel]) -> Callable[[BaseModel, dict], dict] | None:
    """The function ``dump(message, out)`` that adds a message of ``model`` to the map ``out``
    as its wire fields (``model_dump(mode="python")`` byte for byte once packed) and returns
    it, or None for a model pydantic must serialise."""
    plan = _plan(model)
    if plan is None:
        return None
    return lambda message, out: _dump(message, plan, out)
