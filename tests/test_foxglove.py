"""Foxglove: the export (well-known encodings, Foxglove's schemas, one LaserScan per scan, the
frames of REP 103) and the live WebSocket server."""

from __future__ import annotations

import base64
import json
import math
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from shipsim import sim  # noqa: E402
from shipsim.common import codec, keys  # noqa: E402
from shipsim.common.component import Component  # noqa: E402
from shipsim.common.geometry import scan_hits_world  # noqa: E402
from shipsim.common.mcapfile import read  # noqa: E402
from shipsim.common.messages import LidarScan, VesselState  # noqa: E402
from shipsim.services.foxglove import frames  # noqa: E402
from shipsim.services.foxglove.export import export  # noqa: E402
from shipsim.services.foxglove.jsonform import json_form_schema, to_json  # noqa: E402
from shipsim.services.foxglove.layout import layout  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OLD_RECORDING = REPO / "tests" / "data" / "recordings" / "scenario1-otter-0.5s.mcap"
FOXGLOVE_SCHEMAS = {"foxglove.LaserScan", "foxglove.SceneUpdate", "foxglove.FrameTransforms"}

# Open water but for one wall 8 m to starboard (east) of a vessel heading north.
STARBOARD_WALL = """name = "starboard-wall"
time_limit = 60.0
[[obstacles]]
kind = "rectangle"
id = "wall"
center = [10.0, 8.0]
length = 30.0
width = 1.0
[[vessels]]
id = "own"
kind = "otter"
start = [0.0, 0.0]
heading_deg = 0.0
[vessels.mission]
goal = [60.0, 0.0]
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """scenario1 (Otter, 6 s) recorded, then exported."""
    d = tmp_path_factory.mktemp("fox")
    sim.run("scenario1", vessel="otter", max_time=6.0, record=d / "recording.mcap")
    return d / "recording.mcap", export(d / "recording.mcap", d / "foxglove.mcap")


def _decoded(path: Path, topics=None):
    with path.open("rb") as f:
        yield from make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=topics)


def test_the_export_has_only_well_known_encodings_and_foxglove_schema_names(exported):
    _, done = exported
    with done.path.open("rb") as f:
        summary = make_reader(f).get_summary()
    kinds = {(ch.message_encoding, summary.schemas[ch.schema_id].encoding) for ch in summary.channels.values()}
    assert kinds <= {("protobuf", "protobuf"), ("json", "jsonschema")}
    names = {
        enc: {summary.schemas[ch.schema_id].name for ch in summary.channels.values() if ch.message_encoding == enc}
        for enc in ("protobuf", "json")
    }
    assert names["protobuf"] == FOXGLOVE_SCHEMAS
    assert {"shipsim.VesselState/1", "shipsim.LidarScan/1", "shipsim.WorldGeometry/1"} <= names["json"]
    assert "msgpack" not in {ch.message_encoding for ch in summary.channels.values()}


def test_one_laserscan_per_recorded_scan_with_the_same_ranges(exported):
    recording, done = exported
    recorded = [codec.decode(m.data) for m in read(recording) if m.topic.endswith("/scan")]
    scans = [dec for _, _, _, dec in _decoded(done.path, ["/vessel/own/scan"])]
    assert len(scans) == len(recorded) > 50
    for fx, sc in zip(scans, recorded):
        ranges = np.asarray(sc.ranges, dtype=float)
        got = np.asarray(fx.ranges)
        assert got.tolist() == (ranges[::-1] if sc.angle_increment > 0 else ranges).tolist()  # inf kept as inf
        assert fx.frame_id == "own" and fx.end_angle > fx.start_angle
        assert fx.timestamp.seconds + fx.timestamp.nanos * 1e-9 == pytest.approx(sc.stamp)


def test_the_json_topics_carry_infinities_as_strings_never_as_infinity(exported):
    _, done = exported
    with done.path.open("rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=["/shipsim/vessel/own/scan"]):
            text = message.data.decode()
            assert "Infinity" not in text and "NaN" not in text
            body = json.loads(text)
            assert body["schema"] == "shipsim.LidarScan/1" and "+inf" in body["ranges"]
            break
        else:
            pytest.fail("no json scan")


def test_the_json_form_validates_against_its_own_schema():
    jsonschema = pytest.importorskip("jsonschema")
    msgs = {type(m): m for m in (codec.decode(r.data) for r in read(OLD_RECORDING))}
    assert {VesselState, LidarScan} <= set(msgs)
    for typ, m in msgs.items():
        schema = json_form_schema(typ)
        jsonschema.Draft202012Validator(schema).validate(json.loads(json.dumps(to_json(m), allow_nan=False)))
        bad = to_json(m) | {"schema": "shipsim.Other/9"}
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.Draft202012Validator(schema).validate(bad)


def test_a_scan_drawn_in_foxglove_lands_where_the_rerun_view_draws_it(tmp_path):
    """A wall to starboard: the LaserScan placed by its frame transform (ENU) falls on the
    points the Rerun view draws (NED, converted), and they are east of the vessel."""
    scenario = tmp_path / "wall.toml"
    scenario.write_text(STARBOARD_WALL)
    sim.run(scenario, max_time=0.3, record=tmp_path / "recording.mcap")
    done = export(tmp_path / "recording.mcap", tmp_path / "fox.mcap")
    states = {
        m.stamp: m
        for m in (codec.decode(r.data) for r in read(tmp_path / "recording.mcap"))
        if isinstance(m, VesselState)
    }
    scans = [m for m in (codec.decode(r.data) for r in read(tmp_path / "recording.mcap")) if isinstance(m, LidarScan)]
    tfs = {}
    fx_scans = []
    for _, channel, _, dec in _decoded(done.path, ["/tf", "/vessel/own/scan"]):
        if channel.topic == "/tf":
            tf = dec.transforms[0]
            tfs[round(tf.timestamp.seconds + tf.timestamp.nanos * 1e-9, 6)] = tf
        else:
            fx_scans.append(dec)
    checked = 0
    for sc, fx in zip(scans, fx_scans):
        state = states[sc.stamp]
        _, rerun_hits = scan_hits_world(state.x, state.y, state.psi, sc)
        tf = tfs[round(sc.stamp, 6)]
        q = tf.rotation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))
        n = len(fx.ranges)
        angles = fx.start_angle + np.arange(n) * (fx.end_angle - fx.start_angle) / (n - 1)
        r = np.asarray(fx.ranges)
        ok = np.isfinite(r)
        a = yaw + angles[ok] + 0.0  # the scan's pose in the vessel frame is the mount: none here
        east = tf.translation.x + fx.pose.position.x + r[ok] * np.cos(a)
        north = tf.translation.y + fx.pose.position.y + r[ok] * np.sin(a)
        fox_ned = np.column_stack([north, east])
        assert len(fox_ned) == len(rerun_hits) > 10
        np.testing.assert_allclose(np.sort(fox_ned, axis=0), np.sort(rerun_hits, axis=0), atol=1e-6)
        assert (east > state.y + 5).all()  # every return is the wall to starboard
        checked += 1
    assert checked >= 3


def test_frames_follow_rep_103():
    assert frames.world_point(10.0, 2.0, 0.5) == (2.0, 10.0, -0.5)  # north 10, east 2, down 0.5
    assert frames.body_point(1.0, 0.5) == (1.0, -0.5, -0.0)  # starboard is -y (port +y)
    for psi, yaw in ((0.0, 90.0), (math.pi / 2, 0.0), (math.pi, -90.0)):
        x, y, z, w = frames.quaternion(0.0, 0.0, psi)
        assert math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))) == pytest.approx(yaw)
    assert frames.bearing_angle(math.radians(30)) == pytest.approx(-math.radians(30))  # starboard: clockwise


def test_a_recording_from_before_the_export_still_exports(tmp_path):
    done = export(OLD_RECORDING, tmp_path / "old.mcap")
    assert done.skipped == 0 and done.counts["/vessel/own/scan"] == sum(
        1 for r in read(OLD_RECORDING) if r.topic.endswith("/own/scan")
    )
    assert json.loads(done.layout.read_text())["configById"]["3D!chase"]["followTf"] == "own"


def test_the_shipped_layout_is_the_layout_of_a_run_of_own():
    shipped = json.loads((REPO / "services" / "foxglove" / "data" / "shipsim.layout.json").read_text())
    assert shipped == layout(["own"])
    panels = shipped["configById"]
    assert {"3D!map", "3D!chase", "Plot!heading", "Plot!clearance"} == set(panels)
    assert any("guidance.psi_d" in p["value"] for p in panels["Plot!heading"]["paths"])


def test_export_command_line(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "recording.mcap").write_bytes(OLD_RECORDING.read_bytes())
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "export", "foxglove", str(run)], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    assert (run / "foxglove.mcap").stat().st_size > 0 and (run / "foxglove.layout.json").exists()
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "export", "foxglove", str(tmp_path / "nothing")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "no recording" in p.stderr


# --------------------------------------------------------------------------- live


def _laserscan_class(schema_b64: str):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName("foxglove.LaserScan"))


@pytest.mark.timeout(300)
def test_a_websocket_client_subscribes_to_the_live_scan_and_decodes_it(tmp_path):
    """The server of ``shipsim run --foxglove``, composed with a real-time run; a client
    (the Foxglove WebSocket protocol, as Foxglove speaks it) subscribes to the scan."""
    from websockets.sync.client import connect

    from shipsim.common.ports import free_port
    from shipsim.services.foxglove.component import FoxgloveServer

    port = free_port()
    stop = threading.Event()
    server = FoxgloveServer("127.0.0.1", port)
    result = {}
    runner = threading.Thread(
        target=lambda: result.update(
            sim.run("scenario1", vessel="otter", max_time=600.0, stop=stop, components=[_Slow(), server])
        )
    )
    runner.start()
    try:
        deadline = time.monotonic() + 120
        while server.port is None and time.monotonic() < deadline:
            time.sleep(0.05)
        with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=60) as ws:
            channels = {}
            while "/vessel/own/scan" not in channels:
                msg = ws.recv(timeout=60)
                if isinstance(msg, str):
                    body = json.loads(msg)
                    if body.get("op") == "advertise":
                        channels |= {c["topic"]: c for c in body["channels"]}
            scan = channels["/vessel/own/scan"]
            assert scan["schemaName"] == "foxglove.LaserScan" and scan["encoding"] == "protobuf"
            subscribe = json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": scan["id"]}]})
            ws.send(subscribe)
            while True:
                msg = ws.recv(timeout=60)
                if isinstance(msg, str) and "Unknown channel" in json.loads(msg).get("message", ""):
                    # foxglove-sdk 0.30 may advertise a new channel to a client a moment before
                    # it takes subscriptions to it (seen at once after the advertisement): ask again
                    time.sleep(0.2)
                    ws.send(subscribe)
                    continue
                if isinstance(msg, bytes) and msg[0] == 1:
                    (sub_id,) = struct.unpack_from("<I", msg, 1)
                    assert sub_id == 7
                    decoded = _laserscan_class(scan["schema"]).FromString(msg[13:])
                    break
        assert decoded.frame_id == "own" and len(decoded.ranges) == 360
        assert any(math.isinf(r) for r in decoded.ranges) and any(math.isfinite(r) for r in decoded.ranges)
    finally:
        stop.set()
        runner.join(timeout=120)
    assert not runner.is_alive() and result["outcome"] == "stopped"


class _Slow(Component):
    """Slows a lockstep run to about real time (100 ms a state), so that a client joining on
    a loaded machine finds the run still going (at 5x, scenario1 could end before it had
    subscribed: the server then drops the scan's channel). The test stops the run as soon as
    it has its scan, so the pace costs it no time."""

    name = "pacer"

    def start(self, io) -> None:
        io.subscribe(keys.state(io.run, "own"), VesselState, lambda key, msg: time.sleep(0.1))


@pytest.mark.timeout(300)
def test_run_with_foxglove_serves_composed_and_plans_the_server_beside_processes(tmp_path):
    from shipsim.deploy.supervisor import RunOptions, plan

    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--vessel",
            "otter",
            "--compose",
            "all",
            "--foxglove",
            "--foxglove-port",
            "0",
            "--max-time",
            "3",
            "--no-report",
            "--no-rrd",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 1, p.stderr  # a timeout at 3 s
    assert "Foxglove live at ws://127.0.0.1:" in p.stderr
    services = plan(RunOptions(scenario="scenario1", run_id="r", autonomous=("own",), foxglove_port=9999))
    assert services["foxglove"] == ("shipsim.services.foxglove", ["--port", "9999"])
    assert "foxglove" not in plan(RunOptions(scenario="scenario1", run_id="r", autonomous=("own",)))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "run",
            "scenario1",
            "--foxglove",
            "--foxglove-port",
            "70000",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and "--foxglove-port must be" in p.stderr
