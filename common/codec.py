"""msgpack codec of shipsim messages.

May touch: msgpack, pydantic. No Zenoh, no files.

:func:`encode` writes a msgpack map whose first key is ``schema`` (``shipsim.<Name>/<v>``),
then the header and fields; arrays as ``{dtype, shape, data}`` with raw little-endian
bytes. :func:`decode` never lets a malformed payload escape as anything but
:class:`DecodeError` (with a one-line ``reason``): size limits are applied while unpacking,
the schema name and version are checked against what the caller expects, and the model
validates every field. Nothing from a payload reaches eval, pickle or a file path.

The Zenoh encoding of a message is ``application/msgpack;shipsim.<Name>/<v>``
(:func:`encoding_of`).
"""

from __future__ import annotations

from typing import TypeVar

import msgpack
from pydantic import ValidationError

from . import wiredump
from .messages import COMPATIBLE, REGISTRY, Message

M = TypeVar("M", bound=Message)

MIME = "application/msgpack"
#: Largest payload decoded at all, bytes (a WorldGeometry of 100k vertices is ~1.7 MB).
MAX_PAYLOAD = 16 * 1024 * 1024
#: Most msgpack arrays and maps in one payload (a message has a few dozen): bounds the
#: memory a hostile payload can make the decoder allocate (16 MB of nested empty lists
#: would otherwise become 16 million Python lists).
MAX_CONTAINERS = 100_000
_LIMITS = dict(
    max_bin_len=MAX_PAYLOAD,
    max_str_len=1024 * 1024,
    max_array_len=200_000,
    max_map_len=100_000,
    max_ext_len=0,
)


class _TooMany(Exception):
    pass


def _counting_hooks():
    count = [0]

    def hook(obj):
        count[0] += 1
        if count[0] > MAX_CONTAINERS:
            raise _TooMany
        return obj

    return hook


class DecodeError(ValueError):
    """A payload that is not a valid shipsim message.

    Attributes
    ----------
    reason : str
        One line saying what is wrong.
    schema : str or None
        The schema name the payload claimed, if it got that far.
    """

    def __init__(self, reason: str, schema: str | None = None) -> None:
        super().__init__(reason)
        self.reason = reason
        self.schema = schema


def encoding_of(message_type: type[Message] | Message) -> str:
    """Zenoh encoding string of a message type, e.g. ``application/msgpack;shipsim.Tick/1``."""
    return f"{MIME};{message_type.SCHEMA}"


_DUMPERS: dict[type, object] = {}


def encode(message: Message) -> bytes:
    """Encode a message as a msgpack map with ``schema`` first (its fields from
    :mod:`.wiredump` where it can, else from pydantic's serializer: the same bytes)."""
    dump = _DUMPERS.get(type(message), _DUMPERS)
    if dump is _DUMPERS:
        dump = _DUMPERS[type(message)] = wiredump.dumper(type(message))
    body = {"schema": message.schema_name()}
    if dump is None:
        body.update(message.model_dump(mode="python"))
    else:
        dump(message, body)
    return msgpack.packb(body, use_bin_type=True)


def encode_slow(message: Message) -> bytes:
    """:func:`encode` through pydantic's serializer alone (the reference the fast path is
    tested against)."""
    body = {"schema": message.schema_name()}
    body.update(message.model_dump(mode="python"))
    return msgpack.packb(body, use_bin_type=True)


def _split_schema(schema: str) -> tuple[str, int]:
    name, sep, version = schema.rpartition("/")
    if not sep or not name or not version.isdigit():
        raise DecodeError(f"schema {schema!r:.80} is not of the form shipsim.Name/version")
    return name, int(version)


def _summarize(err: ValidationError, limit: int = 3) -> str:
    parts = []
    for e in err.errors(include_url=False, include_input=False)[:limit]:
        loc = ".".join(str(p) for p in e["loc"]) or "(message)"
        parts.append(f"{loc}: {e['msg']}")
    more = err.error_count() - limit
    return "; ".join(parts) + (f"; and {more} more" if more > 0 else "")


def decode(payload: bytes | bytearray | memoryview, expected: type[M] | None = None) -> M:
    """Decode and validate one payload.

    Parameters
    ----------
    payload : bytes
        The raw payload.
    expected : Message subclass, optional
        The message type the caller accepts; any registered message if None.

    Returns
    -------
    Message
        A validated, immutable message of the expected type.

    Raises
    ------
    DecodeError
        For any problem at all, with a one-line reason.
    """
    try:
        return _decode(payload, expected)
    except DecodeError:
        raise
    except Exception as exc:  # defence in depth: nothing else may escape
        raise DecodeError(f"undecodable payload ({type(exc).__name__}: {exc})"[:300]) from None


def _decode(payload, expected):
    if not isinstance(payload, (bytes, bytearray, memoryview)):
        raise DecodeError(f"payload must be bytes, got {type(payload).__name__}")
    if len(payload) > MAX_PAYLOAD:
        raise DecodeError(f"payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    # Every container takes at least one byte, so a payload of at most MAX_CONTAINERS bytes
    # cannot hold more: only larger ones need counting (the hooks cost ~1 us per message).
    hooks = {} if len(payload) <= MAX_CONTAINERS else dict.fromkeys(("list_hook", "object_hook"), _counting_hooks())
    try:
        body = msgpack.unpackb(payload, raw=False, strict_map_key=True, **hooks, **_LIMITS)
    except _TooMany:
        raise DecodeError(f"payload holds more than {MAX_CONTAINERS} arrays and maps") from None
    except Exception as exc:
        raise DecodeError(f"not valid msgpack ({type(exc).__name__}: {exc})"[:300]) from None
    if not isinstance(body, dict):
        raise DecodeError(f"payload is a msgpack {type(body).__name__}, not a map")
    schema = body.pop("schema", None)
    if not isinstance(schema, str):
        raise DecodeError("payload has no 'schema' string")
    if expected is not None:
        if schema != expected.SCHEMA and schema not in expected.COMPATIBLE:
            name, version = _split_schema(schema)
            want_name, want_version = _split_schema(expected.SCHEMA)
            if name == want_name:
                raise DecodeError(f"{name} version {version} is not supported (expected {want_version})", schema)
            raise DecodeError(f"expected {expected.SCHEMA}, got {schema!r:.80}", schema)
        model = expected
    else:
        model = REGISTRY.get(schema) or COMPATIBLE.get(schema)
        if model is None:
            raise DecodeError(f"unknown schema {schema!r:.80}", schema)
    try:
        return model.model_validate(body)
    except ValidationError as err:
        raise DecodeError(f"{schema}: {_summarize(err)}".replace("\n", " "), schema) from None
