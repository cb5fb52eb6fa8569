"""MCAP recordings of a run: one channel per key, msgpack messages, JSON Schemas.

May touch: the MCAP file it is given, the ``mcap`` package, the message schemas.

Layout: each Zenoh key is a channel (topic = the key), ``message_encoding = "msgpack"``;
the channel's schema is the message's JSON Schema (``schema_encoding = "jsonschema"``,
name = ``shipsim.<Name>/<v>``) when the payload declared a shipsim encoding, none
otherwise. ``log_time`` is the receive time (wall clock, ns), ``publish_time`` the message's
stamp (simulation time, ns) and ``sequence`` its seq where the payload decodes. Records are
written unchunked and the file is flushed every second, so a crash loses at most the last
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
from mcap.writer import CompressionType, Writer

from shipsim.common import codec
from shipsim.common.messages import REGISTRY
from shipsim.common.schema import json_schema

ENCODING_PREFIX = codec.MIME + ";"


def header_of(payload: bytes, default_ns: int) -> tuple[int, int]:
    """(stamp in ns, seq mod 2^32) read from a payload's msgpack map without validating the
    rest (the recorder keeps everything as sent, valid or not); defaults when absent."""
    try:
        body = msgpack.unpackb(payload, raw=False, strict_map_key=False, **codec._LIMITS)
        stamp, seq = body.get("stamp"), body.get("seq", 0)
        if isinstance(stamp, (int, float)) and not isinstance(stamp, bool) and math.isfinite(stamp) and stamp >= 0:
            return int(round(stamp * 1e9)), int(seq) % 2**32 if isinstance(seq, int) else 0
    except Exception:
        pass
    return default_ns, 0


class Recording:
    """An MCAP file being written."""

    def __init__(self, path: Path, flush_interval: float = 1.0) -> None:
        self.path = Path(path)
        self._f = self.path.open("wb")
        self._w = Writer(self._f, use_chunking=False, compression=CompressionType.NONE)
        self._w.start(profile="", library="shipsim")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.flush_interval = flush_interval
        self._last_flush = time.monotonic()
        self.count = 0

    def _schema_id(self, schema_name: str | None) -> int:
        if schema_name is None or schema_name not in REGISTRY:
            return 0
        if schema_name not in self._schemas:
            data = json.dumps(json_schema(REGISTRY[schema_name])).encode()
            self._schemas[schema_name] = self._w.register_schema(schema_name, "jsonschema", data)
        return self._schemas[schema_name]

    def add(self, key: str, payload: bytes, encoding: str, receive_ns: int) -> None:
        """Append one message as it was sent."""
        schema_name = encoding[len(ENCODING_PREFIX):] if encoding.startswith(ENCODING_PREFIX) else None
        if key not in self._channels:
            self._channels[key] = self._w.register_channel(key, "msgpack", self._schema_id(schema_name),
                                                           {"encoding": encoding})
        stamp_ns, seq = header_of(payload, receive_ns)
        self._w.add_message(self._channels[key], log_time=receive_ns, data=payload, publish_time=stamp_ns,
                            sequence=seq)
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
                    yield Recorded(topic, schemas.get(sid, ""), record.log_time, record.publish_time,
                                   record.sequence, record.data)
        except Exception:
            return  # a truncated tail: everything before it has been yielded
