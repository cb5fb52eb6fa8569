"""shipsim messages as plain JSON, with a JSON Schema of that form (for Foxglove's json topics).

May touch: numpy, the message models and their schemas (:mod:`shipsim.common.schema`).

The wire form is msgpack, whose arrays are ``{dtype, shape, data}`` maps of raw bytes: JSON
has no bytes, and Foxglove plots numbers. So in the JSON form

- every array field is a (nested) JSON array of numbers, in the array's own shape;
- a value that is +inf or -inf (a LiDAR ray with no return, a clearance with nothing near)
  is the string ``"+inf"`` or ``"-inf"``: JSON has no infinities, and ``Infinity`` is not
  JSON. shipsim messages never hold NaN;
- everything else is as in the msgpack map (``schema`` first, the same field names).
"""

from __future__ import annotations

import copy
import math

import numpy as np
from pydantic import BaseModel

from shipsim.common.messages import Message
from shipsim.common.schema import json_schema

#: The JSON form of +inf and -inf.
POS_INF, NEG_INF = "+inf", "-inf"

_NUMBER = {
    "anyOf": [{"type": "number"}, {"enum": [POS_INF, NEG_INF]}],
    "description": 'a number; +inf and -inf are the strings "+inf" and "-inf"',
}


def _value(v):
    if isinstance(v, float):
        if math.isinf(v):
            return POS_INF if v > 0 else NEG_INF
        return v
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "f" and not np.isfinite(v).all():
            return _value(v.astype(object).tolist())
        return v.tolist()
    if isinstance(v, BaseModel):  # a nested model
        return {name: _value(getattr(v, name)) for name in type(v).model_fields}
    if isinstance(v, (list, tuple)):
        return [_value(x) for x in v]
    if isinstance(v, dict):
        return {k: _value(x) for k, x in v.items()}
    return v


def to_json(message: Message) -> dict:
    """The JSON form of a message (see the module's docstring)."""
    out = {"schema": message.SCHEMA}
    for name in type(message).model_fields:
        out[name] = _value(getattr(message, name))
    return out


def _is_array_map(node: dict) -> bool:
    props = node.get("properties")
    return isinstance(props, dict) and set(props) == {"dtype", "shape", "data"}


def _array_schema(node: dict) -> dict:
    """The JSON form of an array map's schema: nested arrays of numbers, its fixed sizes kept."""
    dims = node["properties"]["shape"]["prefixItems"]
    item: dict = _NUMBER
    for dim in reversed(dims[1:]):
        item = {
            "type": "array",
            "items": item,
            **({"minItems": dim["const"], "maxItems": dim["const"]} if "const" in dim else {}),
        }
    first = dims[0]
    out = {"type": "array", "items": item, "description": node.get("description", "numeric array")}
    if "const" in first:
        out |= {"minItems": first["const"], "maxItems": first["const"]}
    return out


def _convert(node):
    if isinstance(node, dict):
        if _is_array_map(node):
            return _array_schema(node)
        if node.get("type") == "number":
            rest = {
                k: v
                for k, v in node.items()
                if k not in ("type", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")
            }
            return {**rest, "anyOf": copy.deepcopy(_NUMBER["anyOf"])}
        return {k: _convert(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_convert(v) for v in node]
    return node


def json_form_schema(message_type: type[Message]) -> dict:
    """The JSON Schema of a message's JSON form (bounds of numbers are the msgpack schema's;
    see ``shipsim schema``)."""
    schema = _convert(json_schema(message_type))
    schema["$id"] = schema["$id"].replace(".schema.json", ".json-form.schema.json")
    schema["description"] = (
        schema.get("description", "") + ' (JSON form: arrays as JSON arrays, +/-inf as the strings "+inf"/"-inf")'
    ).strip()
    return schema
