"""An unchunked MCAP writer whose Message records cost one struct pack each.

May touch: the binary stream it is given, the ``mcap`` package's record classes.

The recorder writes every message of a run (6-7 per lockstep step); the ``mcap`` package's
:class:`mcap.writer.Writer` spends most of its time per message in Python-level record
building, so this writer packs each Message record's head itself (MCAP specification,
"Message", op 0x05: opcode uint8, record length uint64, channel_id uint16, sequence uint32,
log_time uint64, publish_time uint64, then the data; little-endian) and writes it straight
to the stream. The rarer records (header, schemas, channels, the summary) are written with
the package's own record classes. The file is what ``Writer(use_chunking=False,
compression=NONE)`` writes for the same calls, byte for byte (``tests/test_recorder_input.py``):
the data section, then a summary of the schemas, the channels, the statistics and empty
chunk, attachment and metadata index groups, their summary offsets, and the footer with the
summary's CRC-32 (MCAP specification, "Footer": over the summary section up to and
including the footer's ``summary_offset_start``).
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Channel, DataEnd, Footer, Header, Schema, Statistics, SummaryOffset

#: The MCAP magic, at the start and the end of a file (MCAP specification, "Magic").
MAGIC = bytes([0x89, 0x4D, 0x43, 0x41, 0x50, 0x30, 0x0D, 0x0A])
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_OP_MESSAGE = int(Opcode.MESSAGE)
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, length, summary_start, summary_offset_start
#: The summary's index groups an unchunked file without attachments or metadata has, empty.
_EMPTY_GROUPS = (Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX)


class McapWriter:
    """Writes an unchunked, uncompressed MCAP file to ``stream``.

    Parameters
    ----------
    stream : binary file
        Where the file goes (not closed by :meth:`finish`).
    profile, library : str
        The header's profile and library strings.
    """

    def __init__(self, stream: IO[bytes], profile: str = "", library: str = "shipsim") -> None:
        self._stream = stream
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._counts: dict[int, int] = {}  # channel id -> messages, in the order of their first
        self.message_count = 0
        self._start = self._end = 0  # log times, ns
        self._finished = False
        stream.write(MAGIC)
        self._write(Header(profile=profile, library=library))

    def _write(self, record) -> None:
        builder = RecordBuilder()
        record.write(builder)
        self._stream.write(builder.end())

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a Schema record; its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._write(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """Write a Channel record; its id (1, 2, ...)."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata),
        )
        self._channels.append(channel)
        self._write(channel)
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int) -> None:
        """Write one Message record (times in ns, ``sequence`` < 2^32)."""
        self._stream.write(
            _MESSAGE_HEAD.pack(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time) + data
        )
        if self.message_count == 0 or log_time < self._start:
            self._start = log_time
        if log_time > self._end:
            self._end = log_time
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        self.message_count += 1

    def finish(self) -> None:
        """Write the data end, the summary, the footer and the closing magic (idempotent)."""
        if self._finished:
            return
        self._finished = True
        self._write(DataEnd(data_section_crc=0))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets = []

        def group(opcode, records) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(opcode, summary_start + begin, summary.count - begin))

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        stats = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=self._counts,
            chunk_count=0,
            message_count=self.message_count,
            message_end_time=self._end,
            message_start_time=self._start,
            metadata_count=0,
            schema_count=len(self._schemas),
        )
        group(Opcode.STATISTICS, [stats])
        for opcode in _EMPTY_GROUPS:
            group(opcode, [])
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(_FOOTER_HEAD.pack(Opcode.FOOTER, 20, summary_start, summary_offset_start), zlib.crc32(data))
        self._stream.write(data)
        self._write(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc))
        self._stream.write(MAGIC)
