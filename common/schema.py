"""JSON Schema of every message, for users of other languages.

May touch: the message models; :func:`write_schemas` writes into the folder it is given.

Each schema describes the msgpack map of one message as a JSON Schema (draft 2020-12):
``schema`` is a constant (``shipsim.<Name>/<v>``); array fields are objects
``{dtype, shape, data}`` whose ``data`` carries the keyword ``"x-msgpack": "bin"``
(raw bytes have no JSON type: a validator in another language maps the keyword to its
byte-array type, as ``tests/node`` does).
"""

from __future__ import annotations

import json
from pathlib import Path

from .messages import MESSAGES, Message

DIALECT = "https://json-schema.org/draft/2020-12/schema"


def json_schema(message_type: type[Message]) -> dict:
    """The JSON Schema of one message's payload map."""
    schema = message_type.model_json_schema(mode="validation")
    names = (
        {"const": message_type.SCHEMA}
        if not message_type.COMPATIBLE
        else {"enum": [message_type.SCHEMA, *message_type.COMPATIBLE]}
    )  # an older version's payload is valid too
    schema["properties"] = {"schema": {**names, "description": "schema name/version"}, **schema["properties"]}
    schema["required"] = ["schema", *schema.get("required", [])]
    _tidy_discriminators(schema, schema.get("$defs", {}))
    schema["title"] = message_type.SCHEMA
    schema["$id"] = schema_filename(message_type)
    return {"$schema": DIALECT, **schema}


def _tidy_discriminators(node, defs: dict) -> None:
    """Turn pydantic's tagged unions into plain JSON Schema: drop the OpenAPI-only
    ``discriminator`` keyword and make every variant require its tag instead (the codec
    always writes it; pydantic cannot pick a variant without it), so ``oneOf`` decides."""
    if isinstance(node, dict):
        disc = node.pop("discriminator", None)
        if isinstance(disc, dict) and "propertyName" in disc:
            node.setdefault("type", "object")
            for ref in disc.get("mapping", {}).values():
                variant = defs[ref.rsplit("/", 1)[-1]]
                required = variant.setdefault("required", [])
                if disc["propertyName"] not in required:
                    required.insert(0, disc["propertyName"])
        for value in node.values():
            _tidy_discriminators(value, defs)
    elif isinstance(node, list):
        for value in node:
            _tidy_discriminators(value, defs)


def schema_filename(message_type: type[Message]) -> str:
    """File name of a message's schema, e.g. ``shipsim.LidarScan.v1.schema.json``."""
    return f"{message_type.SCHEMA.replace('/', '.v')}.schema.json"


def write_schemas(out: Path) -> list[Path]:
    """Write one ``<schema>.schema.json`` per message into ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for m in MESSAGES:
        path = out / schema_filename(m)
        path.write_text(json.dumps(json_schema(m), indent=2, sort_keys=False) + "\n")
        paths.append(path)
    return paths
