"""The recorder never dies of a payload: whatever arrives is recorded as sent, and a stamp
MCAP cannot hold (its times are unsigned 64-bit nanoseconds) gets the receive time instead
and is counted."""

from __future__ import annotations

import math
import signal
import sys

import msgpack
import numpy as np
import pytest
import zenoh

from conftest import wait_until
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.mcapfile import MAX_TIME_NS, Recording, header_of, read
from shipsim.common.messages import Health, LidarScan, VesselState, TwinShaft
from shipsim.common.zenoh_config import BusConfig

RECEIVED = 1_700_000_000_000_000_000  # a wall-clock receive time, ns


def _state(stamp: float = 1.0) -> VesselState:
    return VesselState(
        stamp=stamp,
        seq=3,
        vessel_id="own",
        kind="otter",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
    )


def _with(**fields) -> bytes:
    doc = msgpack.unpackb(codec.encode(_state()))
    doc.update(fields)
    return msgpack.packb(doc, use_bin_type=True)


#: Payloads whose stamp MCAP cannot hold, as a hostile or buggy publisher sends them.
UNREPRESENTABLE = {
    "1e11 s": msgpack.packb({"stamp": 1e11}),
    "2**64-1 s, schema-valid otherwise": _with(stamp=2**64 - 1),
    "1e308 s": _with(stamp=1e308),
    "just past the largest ns": _with(stamp=(MAX_TIME_NS + 1) / 1e9),
    "NaN": _with(stamp=math.nan),
    "+inf": _with(stamp=math.inf),
    "negative": _with(stamp=-1.0),
    "negative int": _with(stamp=-(2**63)),
    "string": _with(stamp="12.5"),
    "nil": _with(stamp=None),
    "bool": _with(stamp=True),
    "list": _with(stamp=[1.0] * 100),
    "map": _with(stamp={"s": 1.0}),
}
#: Payloads with no stamp at all.
UNSTAMPED = {
    "list": msgpack.packb([1, 2, 3]),
    "int": msgpack.packb(7),
    "string": msgpack.packb("x"),
    "empty": b"",
    "random bytes": bytes(range(256)),
    "truncated": codec.encode(_state())[:9],
    "map without stamp": msgpack.packb({"a": None}),
    "non-string keys": msgpack.packb({1: 2, (3,): 4}),
    "deep nesting": b"\x91" * 100_000 + b"\x00",
    "wide nesting": msgpack.packb({"x": [[] for _ in range(190_000)]}),
}


def test_a_stamp_mcap_cannot_hold_is_recorded_with_its_receive_time_and_counted(tmp_path):
    rec = Recording(tmp_path / "r.mcap")
    for payload in UNREPRESENTABLE.values():
        rec.add("shipsim/h/vessel/own/state", payload, codec.encoding_of(VesselState), RECEIVED)
    for payload in UNSTAMPED.values():
        rec.add("shipsim/h/anything", payload, "application/octet-stream", RECEIVED)
    huge = msgpack.packb({"stamp": 1e11, "x": b"\0" * (codec.MAX_PAYLOAD + 1)})  # beyond what decodes
    rec.add("shipsim/h/anything", huge, "application/octet-stream", RECEIVED)
    good = codec.encode(_state(12.5))
    rec.add("shipsim/h/vessel/own/state", good, codec.encoding_of(VesselState), RECEIVED + 1)
    rec.close()
    got = list(read(tmp_path / "r.mcap"))
    assert [m.data for m in got] == [*UNREPRESENTABLE.values(), *UNSTAMPED.values(), huge, good]  # all, as sent
    assert all(m.publish_time == m.log_time == RECEIVED for m in got[:-1])
    assert got[-1].publish_time == 12_500_000_000 and got[-1].sequence == 3
    assert rec.unrepresentable_stamps == len(UNREPRESENTABLE) + 1 and rec.unstamped == len(UNSTAMPED)
    assert rec.count == len(got)


def test_the_largest_stamps_that_fit_keep_their_own_time():
    assert header_of(_with(stamp=0.0), RECEIVED)[::2] == (0, "stamped")
    assert header_of(_with(stamp=18_446_744_073), RECEIVED)[::2] == (18_446_744_073 * 10**9, "stamped")
    assert header_of(_with(stamp=1.8e10), RECEIVED)[::2] == (18_000_000_000 * 10**9, "stamped")
    assert header_of(_with(seq=2**64 - 1), RECEIVED)[1] == 2**32 - 1  # MCAP's sequence is 32 bits


def test_any_bytes_at_all_are_recorded(tmp_path):
    rng = np.random.default_rng(25)
    rec = Recording(tmp_path / "r.mcap")
    sent = []
    for i in range(2000):
        raw = codec.encode(_state(float(i)))
        cut = bytearray(raw)
        for _ in range(int(rng.integers(1, 4))):  # flip a few bytes anywhere: header, stamp, body
            cut[int(rng.integers(0, len(cut)))] = int(rng.integers(0, 256))
        sent.append(bytes(cut[: int(rng.integers(0, len(cut) + 1))]))
        rec.add("shipsim/h/vessel/own/state", sent[-1], codec.encoding_of(VesselState), RECEIVED + i)
    rec.close()
    assert [m.data for m in read(tmp_path / "r.mcap")] == sent


@pytest.mark.integration
def test_the_recorder_process_survives_hostile_stamps_on_any_key(tmp_path, router, procs):
    """Through Zenoh: the 21-byte ``{"stamp": 1e11}`` that crashed it, and the rest, on keys
    under shipsim/<run>/; it keeps its pid, counts them, and the file holds them all."""
    out = tmp_path / "h.mcap"
    rec = procs(
        [sys.executable, "-m", "shipsim.services.recorder", "--run", "h", "--out", str(out), "--connect", router]
    )
    scan = LidarScan(
        stamp=1.0,
        vessel_id="own",
        angle_first=np.pi,
        angle_increment=-np.pi / 180,
        range_min=0.2,
        range_max=40.0,
        ranges=np.full(360, 10.0, "<f4"),
    )
    with Bus("probe", "h", BusConfig(connect=[router])) as probe:

        def health() -> Health | None:
            got = probe.query(keys.health("h", "recorder"), Health, timeout=0.5)
            return got[0] if got else None

        alive = []  # its token comes after its subscription: then nothing sent is missed
        probe.watch_liveliness(keys.alive("h", "recorder"), lambda key, up: alive.append(up))
        assert wait_until(lambda: True in alive, 30.0), "the recorder is up"
        sent = 0
        pubs = {
            k: probe.session.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
            for k in (keys.state("h", "own"), keys.cmd("h", "own"), "shipsim/h/anything/at/all")
        }
        for i, payload in enumerate([*UNREPRESENTABLE.values(), *UNSTAMPED.values(), codec.encode(scan)]):
            list(pubs.values())[i % 3].put(payload)
            sent += 1
        assert wait_until(lambda: (h := health()) is not None and h.details.get("recorded", 0) >= sent, 30.0)
        h = health()
        assert rec.poll() is None, "the recorder is still running"
        assert h.details["unrepresentable_stamps"] == len(UNREPRESENTABLE)
        assert h.details["unstamped"] == len(UNSTAMPED)
        assert h.details["failed"] == 0
    rec.send_signal(signal.SIGTERM)
    assert rec.wait(timeout=20) == 0
    assert len([m for m in read(out) if "/svc/" not in m.topic]) == sent


def test_the_report_figures_draw_a_recording_that_holds_what_a_stray_client_sent(tmp_path):
    """The figures of `shipsim run` come from the recording, which keeps every message as
    sent: a valid state with another actuator kind on the Otter's key (it crashed the
    report in the schema fuzz), a state of another vessel on its key, extreme positions."""
    pytest.importorskip("matplotlib")
    from shipsim.common.messages import RudderShaft, WorldGeometry
    from shipsim.services.recorder.report import figures, load

    rec = Recording(tmp_path / "recording.mcap")
    key = keys.state("h", "own")
    for i in range(5):
        rec.add(key, codec.encode(_state(float(i))), codec.encoding_of(VesselState), RECEIVED + i)
    odd = VesselState(
        stamp=5.0,
        vessel_id="own",
        kind="otter",
        x=1e7,
        y=-1e7,
        psi=999.0,
        u=1e3,
        actuators=RudderShaft(rudder_angle=3.0, shaft_speed=-1e4),
    )
    intruder = VesselState(
        stamp=6.0,
        vessel_id="intruder",
        kind="otter",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
    )
    for msg in (odd, intruder):
        rec.add(key, codec.encode(msg), codec.encoding_of(VesselState), RECEIVED + 9)
    geometry = WorldGeometry(stamp=0.0, obstacles=[], x_min=-1e7, x_max=1e7, y_min=-1e7, y_max=1e7)
    rec.add(keys.geometry("h"), codec.encode(geometry), codec.encoding_of(WorldGeometry), RECEIVED)
    rec.add("shipsim/h/somewhere/else", codec.encode(_state(7.0)), codec.encoding_of(VesselState), RECEIVED)
    rec.close()
    assert set(load(tmp_path)["states"]) == {"own"} and len(load(tmp_path)["states"]["own"]) == 6
    paths = figures(tmp_path)
    assert [p.name for p in paths] == ["trajectory.png", "min_distance.png", "heading.png", "actuators.png"]


def _write(path, writer_class) -> None:
    """Schemas, channels and messages (some out of time order, a sequence beyond 32 bits mod
    2^32) through ``writer_class``, with fixed times."""
    from mcap.writer import CompressionType, Writer

    with open(path, "wb") as f:
        if writer_class is Writer:
            w = Writer(f, use_chunking=False, compression=CompressionType.NONE)
            w.start(profile="", library="shipsim")
        else:
            w = writer_class(f, profile="", library="shipsim")
        sid = w.register_schema("shipsim.VesselState/1", "jsonschema", b'{"type": "object"}')
        state = w.register_channel("shipsim/r/vessel/own/state", "msgpack", sid, {"encoding": "x"})
        other = w.register_channel("shipsim/r/other", "msgpack", 0, {})
        for channel, log, data, seq in [
            (state, RECEIVED + 30, codec.encode(_state(1.0)), 3),
            (other, RECEIVED + 10, b"\x01\x02", (2**33 + 5) % 2**32),
            (state, RECEIVED + 50, codec.encode(_state(1.1)), 4),
            (other, RECEIVED + 40, b"", 0),
        ]:
            w.add_message(channel, log_time=log, data=data, publish_time=log - 7, sequence=seq)
        late = w.register_channel("shipsim/r/late", "msgpack", sid, {})  # a channel after messages
        w.add_message(late, log_time=RECEIVED + 45, data=b"\x90", publish_time=0, sequence=1)
        w.finish()


def test_the_recorders_mcap_writer_writes_the_file_the_mcap_package_writes(tmp_path):
    """common/mcapwriter.py packs its Message records itself: the file is byte for byte what
    the mcap package's Writer makes of the same calls, summary and footer CRC included."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    from shipsim.common.mcapwriter import McapWriter

    _write(tmp_path / "ours.mcap", McapWriter)
    _write(tmp_path / "theirs.mcap", Writer)
    assert (tmp_path / "ours.mcap").read_bytes() == (tmp_path / "theirs.mcap").read_bytes()
    with (tmp_path / "ours.mcap").open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        stats = reader.get_summary().statistics
        assert stats.message_count == 5 and dict(stats.channel_message_counts) == {1: 2, 2: 2, 3: 1}
        assert (stats.message_start_time, stats.message_end_time) == (RECEIVED + 10, RECEIVED + 50)
        got = [(c.topic, m.sequence, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert got[1] == ("shipsim/r/other", 5, b"\x01\x02")
    assert [m.data for m in read(tmp_path / "ours.mcap")][-1] == b"\x90"
