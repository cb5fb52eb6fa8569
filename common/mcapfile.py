"""MCAP recordings of a run: one channel per key, msgpack messages, JSON Schemas.

May touch: the MCAP file it is given, the ``mcap`` package, the message schemas.

Layout: each Zenoh key is a channel (topic = the key), ``message_encoding = "msgpack"``;
the channel's schema is the message's JSON Schema (``schema_encoding = "jsonschema"``,
name = ``shipsim.<Name>/<v>``) when the payload declared a shipsim encoding, none
otherwise. ``log_time`` is the receive time (wall clock, ns), ``publish_time`` the message's
stamp (simulation time, ns) and ``sequence`` its seq (mod 2^32) where the payload decodes;
a payload with no stamp, or one MCAP's unsigned 64-bit nanoseconds cannot hold (NaN,
negative, a string, 1e11 s), is recorded as sent with its receive time as publish time and
counted (:attr:`Recording.unrepresentable_stamps`, :attr:`Recording.unstamped`). Records are
written unchunked (:mod:`.mcapwriter`) and the file is flushed every second, so a crash loses at most the last
second; a file cut short still reads up to the cut (:func:`read`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import msgpack
from mcap.stream_reader import StreamReader
from mcap.records import Channel, Message as McapMessage, Schema

from shipsim.common import codec
from shipsim.common.messages import REGISTRY
from shipsim.common.mcapwriter import McapWriter
from shipsim.common.schema import json_schema

ENCODING_PREFIX = codec.MIME + ";"


#: Largest MCAP time: times are unsigned 64-bit nanoseconds (MCAP specification, "Message"
#: record: ``log_time`` and ``publish_time`` are uint64; ``sequence`` is uint32).
MAX_TIME_NS = 2**64 - 1
_SCALAR = frozenset(
    [*range(0x00, 0x80), *range(0xE0, 0x100), 0xC0, 0xC2, 0xC3, 0xCA, 0xCB, *range(0xCC, 0xD4)]
)  # msgpack first bytes of nil, bool, int, float
_STR = frozenset([*range(0xA0, 0xC0), 0xD9, 0xDA, 0xDB])  # fixstr, str8/16/32

#: :func:`header_of` statuses.
STAMPED, UNSTAMPED, UNREPRESENTABLE = "stamped", "unstamped", "unrepresentable"
_PRESENT = object()  # a header field that is there but no number (a string, a list, nil)


def _header_fields(payload: bytes) -> tuple[object, object, bool]:
    """(stamp, seq, is_map) of a msgpack map, reading only scalar values under string keys and
    skipping everything else unbuilt (a hostile 16 MB of nested containers costs no memory)."""
    u = msgpack.Unpacker(raw=False, strict_map_key=False, max_buffer_size=max(1, len(payload)), **codec._LIMITS)
    u.feed(payload)
    try:
        n = u.read_map_header()
    except Exception:
        return None, None, False
    stamp = seq = None
    try:
        for _ in range(n):
            if payload[u.tell()] not in _STR:
                u.skip()  # a key that is no string: skip it and its value
                u.skip()
                continue
            key = u.unpack()
            if key in ("stamp", "seq") and payload[u.tell()] in _SCALAR:
                value = u.unpack()
            else:
                u.skip()
                value = _PRESENT
            if key == "stamp":
                stamp = _PRESENT if value is None else value
            elif key == "seq":
                seq = value
            if stamp is not None and seq is not None:
                break
    except Exception:  # cut short or malformed further on: what was read before holds
        pass
    return stamp, seq, True


def stamp_ns(stamp: object) -> int | None:
    """A stamp (s) as MCAP nanoseconds, or None where it has none: not a number, NaN, Inf,
    negative, or beyond :data:`MAX_TIME_NS` (about 1.8e10 s)."""
    if isinstance(stamp, bool) or not isinstance(stamp, (int, float)):
        return None
    if isinstance(stamp, float):
        if not math.isfinite(stamp):
            return None
        scaled = stamp * 1e9
        if not math.isfinite(scaled):
            return None
        ns = int(round(scaled))
    else:
        ns = stamp * 10**9
    return ns if 0 <= ns <= MAX_TIME_NS else None


def header_of(payload: bytes, default_ns: int) -> tuple[int, int, str]:
    """(stamp in ns, seq mod 2^32, status) read from a payload's msgpack map without validating
    the rest (the recorder keeps everything as sent, valid or not). Status :data:`STAMPED`;
    :data:`UNSTAMPED` for a payload with no stamp (not a map, undecodable, no ``stamp``) and
    :data:`UNREPRESENTABLE` for a stamp MCAP cannot hold: both get ``default_ns`` (the receive
    time). Never raises."""
    try:
        stamp, seq, _ = _header_fields(bytes(payload))
    except Exception:  # truncated or malformed msgpack
        stamp, seq = None, None
    seq = seq % 2**32 if isinstance(seq, int) and not isinstance(seq, bool) else 0
    if stamp is None:
        return default_ns, seq, UNSTAMPED
    ns = stamp_ns(stamp)
    if ns is None:
        return default_ns, seq, UNREPRESENTABLE
    return ns, seq, STAMPED


class Recording:
    """An MCAP file being written."""

    def __init__(self, path: Path, flush_interval: float = 1.0) -> None:
        self.path = Path(path)
        # a large buffer: one write to the file per ~1 MiB (flush() empties it every second)
        self._f = self.path.open("wb", buffering=1 << 20)
        self._w = McapWriter(self._f, profile="", library="shipsim")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self.count = 0
        #: Messages whose stamp MCAP cannot hold (NaN, negative, not a number, beyond 2^64-1
        #: ns): recorded with their receive time as publish time.
        self.unrepresentable_stamps = 0
        #: Messages with no stamp at all (not a msgpack map, or no ``stamp``): likewise.
        self.unstamped = 0

    def _schema_id(self, schema_name: str | None) -> int:
        if schema_name is None or schema_name not in REGISTRY:
            return 0
        if schema_name not in self._schemas:
            data = json.dumps(json_schema(REGISTRY[schema_name])).encode()
            self._schemas[schema_name] = self._w.register_schema(schema_name, "jsonschema", data)
        return self._schemas[schema_name]

    def add(self, key: str, payload: bytes, encoding: str, receive_ns: int, message=None) -> None:
        """Append one message as it was sent, whatever it holds (only the receive time, which
        the recorder takes itself, must be a valid MCAP time). ``message``: the payload
        decoded already (in process), whose stamp and seq then need no second reading."""
        receive_ns = min(max(0, int(receive_ns)), MAX_TIME_NS)
        payload = bytes(payload)
        channel = self._channels.get(key)
        if channel is None:
            schema_name = encoding[len(ENCODING_PREFIX) :] if encoding.startswith(ENCODING_PREFIX) else None
            channel = self._channels[key] = self._w.register_channel(
                key, "msgpack", self._schema_id(schema_name), {"encoding": encoding}
            )
        if message is not None and (ns := stamp_ns(message.stamp)) is not None:
            publish_ns, seq, status = ns, message.seq % 2**32, STAMPED
        else:
            publish_ns, seq, status = header_of(payload, receive_ns)
        if status == UNREPRESENTABLE:
            self.unrepresentable_stamps += 1
        elif status == UNSTAMPED:
            self.unstamped += 1
        self._w.add_message(channel, receive_ns, payload, publish_ns, seq)
        self.count += 1
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        self._f.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finish the file (its summary) and close it; idempotent."""
        if self._f.closed:
            return
        self._w.finish()
        self._f.close()


@dataclass
class Recorded:
    """One message read back: channel topic, schema name, receive time, stamp, payload."""

    topic: str
    schema: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


def read(path: Path) -> Iterator[Recorded]:
    """Every message of a recording in file order (also of a file cut short by a crash)."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}
    with Path(path).open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.schema_id)
                elif isinstance(record, McapMessage):
                    topic, sid = channels[record.channel_id]
                    yield Recorded(
                        topic, schemas.get(sid, ""), record.log_time, record.publish_time, record.sequence, record.data
                    )
        except Exception:
            return  # a truncated tail: everything before it has been yielded
