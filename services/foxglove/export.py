"""A recording as an MCAP that Foxglove opens and draws with no setup (``shipsim export foxglove``).

May touch: the recording it reads, the MCAP and layout files it writes, ``foxglove``.

The recording's messages (msgpack, which Foxglove does not decode) go through
:class:`~.sink.Sink`: Foxglove's own schemas for the scene, scans and frames (protobuf),
and every message again in its JSON form with its JSON Schema. The served messages
(geometry, fleet, missions) come first, the rest in the order they were recorded; payloads
that are not shipsim messages are left out and counted. Beside the file goes a layout
(``<name>.layout.json``) for the run's vessels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import foxglove

from shipsim.common import codec
from shipsim.common.mcapfile import read
from shipsim.common.messages import SERVED_MESSAGES, Fleet

from .layout import layout
from .sink import Sink


@dataclass
class Exported:
    """What an export wrote."""

    path: Path
    layout: Path
    messages: int
    skipped: int
    counts: dict[str, int] = field(default_factory=dict)


def export(recording: Path, out: Path) -> Exported:
    """Write ``recording`` (a shipsim MCAP) as the Foxglove MCAP ``out`` (replaced if it
    exists) and its layout beside it."""
    served, rest, skipped = [], [], 0
    for m in read(recording):
        try:
            msg = codec.decode(m.data)
        except codec.DecodeError:
            skipped += 1
            continue
        (served if isinstance(msg, SERVED_MESSAGES) else rest).append((m.topic, msg))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    context = foxglove.Context()
    writer = foxglove.open_mcap(out, allow_overwrite=True, context=context)
    sink = Sink(context)
    last = 0.0
    try:
        for key, msg in served + rest:
            sink.message(key, msg)
            last = max(last, msg.stamp)
        sink.finish(last)
    finally:
        writer.close()
    vessels = [v.vessel_id for _, m in served if isinstance(m, Fleet) for v in m.vessels]
    layout_path = out.with_name(out.name.removesuffix(".mcap") + ".layout.json")
    layout_path.write_text(json.dumps(layout(list(dict.fromkeys(vessels))), indent=2) + "\n")
    return Exported(out, layout_path, len(served) + len(rest), skipped, dict(sink.counts))
