"""ROS 2 over rmw_zenoh: the wire against rmw_zenoh's documented format (no ROS 2 can be
installed here), the frames (REP 103/105), and a cmd_vel sent the ROS 2 way moving a vessel.

Sources of the format: ros2/rmw_zenoh ``docs/design.md``, ``liveliness_utils.cpp``,
``attachment_helpers.cpp``, ``qos.cpp``, ``rmw_publisher_data.cpp``; the type hashes are the
published ones (REP 2016), which independent ``ros2 topic info -v`` captures agree on.
"""

from __future__ import annotations

import math
import struct
import threading
import time

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytest.importorskip("xxhash")

import zenoh  # noqa: E402

from shipsim.common import codec, frames, keys  # noqa: E402
from shipsim.common.messages import Fleet, LidarConfig, LidarScan, VesselState  # noqa: E402
from shipsim.common.zenoh_config import BusConfig  # noqa: E402
from shipsim.services.ros2 import convert, wire  # noqa: E402

LASER = "sensor_msgs/msg/LaserScan"


# ----------------------------------------------------------------------------- the format


def test_type_hashes_are_the_published_ones_and_rosbags_computes_them():
    # design.md's own example: std_msgs/String on Jazzy
    assert (
        convert.STORE.hash_rihs01("std_msgs/msg/String")
        == "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    )
    for ros_type, (dds, type_hash) in wire.TYPES.items():
        assert convert.STORE.hash_rihs01(ros_type) == type_hash, ros_type
        pkg, _, name = ros_type.split("/")
        assert dds == f"{pkg}::msg::dds_::{name}_"


def test_qos_strings_leave_rmw_zenohs_own_defaults_empty():
    assert wire.qos_string(wire.DEFAULT_QOS) == "::,:,:,:,,"
    assert wire.qos_string(wire.RELIABLE_10) == "::,10:,:,:,,"  # rclcpp's depth 10 is not the default
    assert wire.qos_string(wire.SENSOR_DATA) == "2::,5:,:,:,,"
    assert wire.qos_string(wire.QoS(depth=7)) == "::,7:,:,:,,"  # design.md's talker
    assert wire.qos_string(wire.STATIC) == ":1:,1:,:,:,,"  # tf2's static broadcaster
    assert wire.qos_string(wire.TF) == "::,100:,:,:,,"


def test_data_keys_and_liveliness_tokens_have_rmw_zenohs_layout():
    h = wire.TYPES[LASER][1]
    assert wire.data_key(0, "/own/scan", LASER) == f"0/own/scan/sensor_msgs::msg::dds_::LaserScan_/{h}"
    assert wire.data_key(7, "/tf/", "tf2_msgs/msg/TFMessage").startswith("7/tf/tf2_msgs::msg::dds_::TFMessage_/")
    # a node token as `ros2 topic echo` declares one: @ros2_lv/0/<zid>/0/0/NN/%/%/_ros2cli_1106
    assert (
        wire.node_token(0, "22363ddafe5dc19901b95b42cce0393b", 0, "/", "_ros2cli_1106")
        == "@ros2_lv/0/22363ddafe5dc19901b95b42cce0393b/0/0/NN/%/%/_ros2cli_1106"
    )
    token = wire.endpoint_token(0, "ab12", 3, 5, "MP", "/", "own", "/own/scan", LASER, wire.SENSOR_DATA)
    parts = token.split("/")
    assert parts[:9] == ["@ros2_lv", "0", "ab12", "3", "5", "MP", "%", "%", "own"]
    assert parts[9:] == ["%own%scan", "sensor_msgs::msg::dds_::LaserScan_", h, "2::,5:,:,:,,"]
    with pytest.raises(ValueError):
        wire.endpoint_token(0, "ab12", 3, 5, "XX", "/", "own", "/own/scan", LASER, wire.SENSOR_DATA)


def test_the_attachment_is_33_bytes_and_the_gid_is_xxh3_128_of_the_token():
    g = bytes(range(16))
    a = wire.attachment(1, 1_700_000_000_123_456_789, g)
    assert len(a) == 33 == wire.ATTACHMENT_SIZE
    assert struct.unpack("<qq", a[:16]) == (1, 1_700_000_000_123_456_789) and a[16] == 16 and a[17:] == g
    assert wire.parse_attachment(a) == (1, 1_700_000_000_123_456_789, g)
    for bad in (a[:-1], a[:16] + b"\x0f" + g):
        with pytest.raises(ValueError):
            wire.parse_attachment(bad)
    # XXH3-128 of the empty input is 0x99aa06d3014798d86001c324468d497f (xxHash's test vector):
    # the low 64 bits first, each little-endian, as rmw_zenoh copies them into the GID
    assert wire.gid("") == bytes.fromhex("7f498d4624c30160") + bytes.fromhex("d8984701d306aa99")


@pytest.mark.parametrize(
    "name, ok",
    [("own", True), ("intruder_2", True), ("_x", True), ("2nd", False), ("a-b", False), ("a__b", False), ("", False)],
)
def test_only_ros_names_can_be_nodes(name, ok):
    assert (wire.ros_name_problem(name) is None) == ok


# ----------------------------------------------------------------------------- frames


def _scan_with_obstacle_to_starboard(cfg: LidarConfig, distance: float) -> LidarScan:
    """A full-turn scan (paper eq. 11: ray k at fov/2 - k R) that sees one return abeam to
    starboard (bearing +pi/2)."""
    n = round(cfg.fov / cfg.resolution)
    bearings = cfg.fov / 2 - cfg.resolution * np.arange(n)
    ranges = np.full(n, np.inf, dtype=np.float32)
    k = int(np.argmin(np.abs(bearings - math.pi / 2)))
    ranges[k] = distance
    return LidarScan(
        stamp=12.5,
        seq=3,
        vessel_id="own",
        angle_first=cfg.fov / 2,
        angle_increment=-cfg.resolution,
        range_min=cfg.range_min,
        range_max=cfg.range_max,
        ranges=ranges,
    )


def test_an_obstacle_to_starboard_is_to_the_right_in_ros_frames():
    """Heading north (psi = 0) an obstacle abeam to starboard is east of the vessel: in ROS,
    angle -pi/2 in base_link (y < 0, to the right), and +x (east) of it in map."""
    cfg = LidarConfig()
    scan = _scan_with_obstacle_to_starboard(cfg, 5.0)
    ros = convert.deserialize(convert.serialize(convert.laser_scan(scan, "own/base_link", 0.1), LASER), LASER)
    assert ros.header.frame_id == "own/base_link" and (ros.header.stamp.sec, ros.header.stamp.nanosec) == (12, 5e8)
    assert ros.angle_min == pytest.approx(-math.pi) and ros.angle_increment == pytest.approx(cfg.resolution)
    assert ros.angle_max == pytest.approx(ros.angle_min + (len(scan.ranges) - 1) * ros.angle_increment)
    np.testing.assert_array_equal(ros.ranges, scan.ranges)  # same array order
    k = int(np.argmin(ros.ranges))
    a = ros.angle_min + k * ros.angle_increment
    assert a == pytest.approx(-math.pi / 2, abs=cfg.resolution)
    bx, by = ros.ranges[k] * math.cos(a), ros.ranges[k] * math.sin(a)
    assert by == pytest.approx(-5.0, abs=0.01)  # FLU: to the right
    state = VesselState(
        stamp=12.5,
        vessel_id="own",
        kind="otter",
        x=100.0,
        y=-20.0,
        psi=0.0,
        actuators={"kind": "twin_shaft", "shaft_speed_port": 0.0, "shaft_speed_starboard": 0.0},
    )
    odom = convert.odometry(state)
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    yaw = 2 * math.atan2(q.z, q.w)
    mx, my = p.x + bx * math.cos(yaw) - by * math.sin(yaw), p.y + bx * math.sin(yaw) + by * math.cos(yaw)
    assert (mx, my) == pytest.approx((-20.0 + 5.0, 100.0), abs=0.01)  # 5 m east of the vessel (NED y + 5)


def test_odometry_is_enu_flu_and_a_starboard_turn_is_negative_angular_z():
    state = VesselState(
        stamp=3.25,
        vessel_id="own",
        kind="onrt",
        x=10.0,
        y=4.0,
        z=0.1,
        phi=0.05,
        theta=0.02,
        psi=0.3,
        u=1.1,
        v=0.1,
        w=0.0,
        p=0.01,
        q=0.0,
        r=0.2,
        actuators={"kind": "rudder_shaft", "rudder_angle": 0.1, "shaft_speed": 56.0},
    )
    odom = convert.deserialize(
        convert.serialize(convert.odometry(state), "nav_msgs/msg/Odometry"), "nav_msgs/msg/Odometry"
    )
    assert (odom.header.frame_id, odom.child_frame_id) == ("map", "own/base_link")
    pos = odom.pose.pose.position
    assert (pos.x, pos.y, pos.z) == pytest.approx((4.0, 10.0, -0.1))
    q = odom.pose.pose.orientation
    assert (q.x, q.y, q.z, q.w) == pytest.approx(frames.quaternion(0.05, 0.02, 0.3))
    assert math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2)) == pytest.approx(
        math.pi / 2 - 0.3, abs=2e-3
    )
    tw = odom.twist.twist
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == pytest.approx((1.1, -0.1, -0.2))


def test_an_off_centre_lidar_has_its_own_static_frame():
    centred, off = LidarConfig(), LidarConfig(mount_x=0.8, mount_y=0.2)
    assert convert.lidar_frame("own", centred) == "own/base_link"
    assert convert.lidar_frame("own", off) == "own/lidar"
    assert convert.tf_static(0.0, {"own": centred}) is None
    msg = convert.tf_static(0.0, {"own": off, "buoy": centred})
    (t,) = msg.transforms
    assert (t.header.frame_id, t.child_frame_id) == ("own/base_link", "own/lidar")
    assert (t.transform.translation.x, t.transform.translation.y) == (0.8, -0.2)  # starboard is -y in FLU


def test_a_twist_is_a_setpoint_with_the_yaw_rate_turned_clockwise():
    T, V = convert.STORE.types["geometry_msgs/msg/Twist"], convert.Vector3
    sp = convert.setpoint(T(linear=V(1.2, 0.0, 0.0), angular=V(0.0, 0.0, 0.1)), "own", 4.0, 7)
    assert (sp.vessel_id, sp.speed, sp.yaw_rate, sp.stamp, sp.seq) == ("own", 1.2, -0.1, 4.0, 7)
    for bad in (T(linear=V(math.nan, 0, 0), angular=V(0, 0, 0)), T(linear=V(5e3, 0, 0), angular=V(0, 0, 0))):
        with pytest.raises(ValueError):
            convert.setpoint(bad, "own", 4.0, 8)


# ----------------------------------------------------------------------------- the wire of a run


class _RosSide:
    """What a ROS 2 node's session would see: every sample of the domain (with attachments)
    and every ``@ros2_lv`` token, plus shipsim's own messages of the run to compare with."""

    def __init__(self, endpoint: str, run: str) -> None:
        self.session = zenoh.open(BusConfig(mode="peer", connect=[endpoint]).build())
        self.lock = threading.Lock()
        self.samples: list[tuple[str, bytes, bytes | None, int]] = []
        self.shipsim: list = []
        self.tokens: set[str] = set()  # every token declared
        self.alive: set[str] = set()  # and not undeclared since

        def ros(s):
            with self.lock:
                att = s.attachment
                self.samples.append(
                    (str(s.key_expr), s.payload.to_bytes(), None if att is None else att.to_bytes(), time.time_ns())
                )

        def ours(s):
            with self.lock:
                self.shipsim.append(codec.decode(s.payload.to_bytes()))

        def token(s):
            with self.lock:
                if s.kind == zenoh.SampleKind.PUT:
                    self.tokens.add(str(s.key_expr))
                (self.alive.add if s.kind == zenoh.SampleKind.PUT else self.alive.discard)(str(s.key_expr))

        self._decl = [
            self.session.declare_subscriber("0/**", ros),
            self.session.declare_subscriber(keys.run_all(run), ours),
            self.session.liveliness().declare_subscriber("@ros2_lv/**", token, history=True),
        ]

    def close(self) -> None:
        self.session.close()


def test_a_lockstep_run_is_on_the_wire_exactly_as_rmw_zenoh_writes_it(router):
    from shipsim import sim
    from shipsim.deploy.composed import RunSettings, run_composed
    from shipsim.services.ros2.component import Ros2Bridge

    side = _RosSide(router, "w1")
    try:
        time.sleep(0.5)  # the subscriptions reach the router
        t0 = time.time_ns()
        result = run_composed(
            RunSettings(scenario=sim.load_scenario("scenario1"), max_time=3.0),
            "w1",
            publish=BusConfig(connect=[router]),
            extra=[Ros2Bridge(0)],
        )
        t1 = time.time_ns()
        assert result.status == 1 and result.summary["outcome"] == "timeout"  # cut short at 3 s
        time.sleep(0.5)
        with side.lock:
            samples, ours, tokens, alive = list(side.samples), list(side.shipsim), set(side.tokens), set(side.alive)
    finally:
        side.close()
    type_of = {
        wire.data_key(0, topic, t): t
        for topic, t in (
            ("/own/scan", LASER),
            ("/own/odom", "nav_msgs/msg/Odometry"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            ("/clock", "rosgraph_msgs/msg/Clock"),
        )
    }
    assert {k for k, *_ in samples} == set(type_of)
    # the publishers' tokens (reliable depth 10 for odom, SensorDataQoS for the scan, tf2's depth 100)
    pubs = {t.split("/")[9]: t for t in tokens if t.split("/")[5] == "MP"}
    assert set(pubs) == {"%own%scan", "%own%odom", "%tf", "%clock"}
    assert pubs["%own%scan"].endswith("/2::,5:,:,:,,") and pubs["%own%odom"].endswith("/::,10:,:,:,,")
    assert pubs["%tf"].endswith("/::,100:,:,:,,")
    nodes = sorted(t for t in tokens if t.split("/")[5] == "NN")
    assert [n.split("/")[-1] for n in nodes] == ["own", "shipsim"]
    assert len({t.split("/")[2] for t in tokens}) == 1  # one session id, as one rmw context
    assert not alive  # the nodes leave the ROS graph when the run stops
    gid_of_key = {}
    for topic, token in pubs.items():
        nid, eid = token.split("/")[3:5]
        assert f"{token.split('/')[1]}/{token.split('/')[2]}/{nid}/{nid}/NN/%/%/{token.split('/')[8]}" in {
            n.split("/", 1)[1] for n in nodes
        }  # the endpoint's node is declared
        dds, type_hash = token.split("/")[10:12]
        gid_of_key[f"0/{topic.replace('%', '/').strip('/')}/{dds}/{type_hash}"] = wire.gid(token)
    # every sample: CDR with its encapsulation header, a 33-byte attachment with the GID of its
    # publisher's token, sequence numbers 1, 2, 3, ... and a wall-clock source timestamp
    by_key: dict[str, list] = {}
    for key, payload, att, _ in samples:
        assert payload[:4] == b"\x00\x01\x00\x00"
        assert att is not None and len(att) == 33
        seq, ts, g = wire.parse_attachment(att)
        assert g == gid_of_key[key] and t0 <= ts <= t1
        by_key.setdefault(key, []).append(seq)
    for key, seqs in by_key.items():  # numbered 1, 2, 3, ... in order; the publishers do not block
        # (congestion control DROP), so a composed run faster than this subscriber may lose a few
        assert seqs[0] >= 1 and seqs == sorted(set(seqs)) and len(seqs) >= 0.9 * seqs[-1], (key, seqs)
    # the same content: ranges and poses decoded by rosbags equal shipsim's own messages
    scans = {m.stamp: m for m in ours if isinstance(m, LidarScan)}
    states = {m.stamp: m for m in ours if isinstance(m, VesselState)}
    fleet = next(m for m in ours if isinstance(m, Fleet))
    n_scan = n_odom = 0
    clock = []
    for key, payload, _, _ in samples:
        ros_type = type_of[key]
        msg = convert.deserialize(payload, ros_type)
        if ros_type == LASER:
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            s = scans[min(scans, key=lambda k: abs(k - t))]
            assert abs(s.stamp - t) < 1e-9
            np.testing.assert_array_equal(msg.ranges, s.ranges.astype(np.float32))  # LaserScan has float32
            assert msg.angle_min == pytest.approx(-fleet.vessels[0].lidar.fov / 2)
            assert msg.scan_time == pytest.approx(1 / fleet.vessels[0].lidar.rate)
            n_scan += 1
        elif ros_type == "nav_msgs/msg/Odometry":
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            s = states[min(states, key=lambda k: abs(k - t))]
            p = msg.pose.pose.position
            assert (p.x, p.y, p.z) == pytest.approx(frames.world_point(s.x, s.y, s.z))
            q = msg.pose.pose.orientation
            assert (q.x, q.y, q.z, q.w) == pytest.approx(frames.quaternion(s.phi, s.theta, s.psi))
            n_odom += 1
        elif ros_type == "rosgraph_msgs/msg/Clock":
            clock.append(msg.clock.sec + msg.clock.nanosec * 1e-9)
        else:
            (tf,) = msg.transforms
            assert (tf.header.frame_id, tf.child_frame_id) == ("map", "own/base_link")
    # every sample that arrived (a few may be dropped under congestion, as above)
    assert len(scans) > 20 and n_scan >= 0.9 * len(scans) and n_odom >= 0.9 * len(states)
    assert clock == sorted(clock) and len(clock) >= 0.9 * len(states)  # sim time, one per state time
    assert all(min(abs(c - k) for k in states) < 1e-9 for c in clock)


def test_an_off_centre_lidar_frame_reaches_a_late_tf_static_subscriber(router, tmp_path):
    """/tf_static is transient local (tf2's static broadcaster): a ROS 2 subscriber that joins
    after it was published still gets base_link -> lidar, from the publisher's cache."""
    from pathlib import Path

    import zenoh.ext

    import shipsim.services.world as world
    from shipsim import sim
    from shipsim.common.component import Component
    from shipsim.common.host import Host
    from shipsim.deploy.composed import RunSettings
    from shipsim.services.ros2.component import Ros2Bridge

    text = (Path(world.__file__).parent / "scenarios" / "scenario1.toml").read_text()
    f = tmp_path / "mounted.toml"
    f.write_text(text.replace("rate_hz = 10.0", "rate_hz = 10.0\nmount = [0.5, 0.1]", 1))
    fleet = RunSettings(scenario=sim.load_scenario(str(f))).fleet
    assert fleet.vessels[0].lidar.mount_x == 0.5

    class World(Component):
        name = "world"

        def start(self, io) -> None:
            io.serve(keys.fleet(io.run), fleet)

    stop = threading.Event()
    host = Host("ts", BusConfig(connect=[router]), strict=False, stop=stop)
    bridge = Ros2Bridge(0)
    host.add(bridge)
    host.add(World())
    serving = threading.Thread(target=host.serve, daemon=True)
    serving.start()
    got: list = []
    side = zenoh.open(BusConfig(mode="peer", connect=[router]).build())
    try:
        deadline = time.monotonic() + 10
        while not bridge.vids and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # published well before anyone listens
        key = wire.data_key(0, "/tf_static", "tf2_msgs/msg/TFMessage")
        tokens = [str(r.ok.key_expr) for r in side.liveliness().get("@ros2_lv/0/**", timeout=2.0) if r.ok]
        sub = zenoh.ext.declare_advanced_subscriber(
            side,
            key,
            lambda s: got.append(s.payload.to_bytes()),
            history=zenoh.ext.HistoryConfig(detect_late_publishers=True),
        )
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
        sub.undeclare()
    finally:
        side.close()
        stop.set()
        serving.join(timeout=10)
        host.close()
    assert any(
        t.endswith(
            "/%tf_static/tf2_msgs::msg::dds_::TFMessage_/" + wire.TYPES["tf2_msgs/msg/TFMessage"][1] + "/:1:,1:,:,:,,"
        )
        for t in tokens
    ), tokens
    assert got, "a late subscriber gets /tf_static from the cache"
    (t,) = convert.deserialize(got[0], "tf2_msgs/msg/TFMessage").transforms
    assert (t.header.frame_id, t.child_frame_id) == ("own/base_link", "own/lidar")
    assert (t.transform.translation.x, t.transform.translation.y) == pytest.approx((0.5, -0.1))


@pytest.mark.integration
def test_a_cmd_vel_sent_the_ros2_way_moves_the_vessel_and_bad_ones_are_counted(tmp_path):
    """``shipsim run --mode realtime --ros2 --cmd-vel``: a ROS 2 publisher's Twist (CDR,
    attachment, its liveliness token) on /own/cmd_vel turns the vessel to port at speed; a
    malformed CDR, one with no attachment and one for a vessel not in the run are rejected
    and counted in the ros2 service's health."""
    from conftest import running_stack

    from shipsim.common.messages import Health

    T, V = convert.STORE.types["geometry_msgs/msg/Twist"], convert.Vector3
    key = wire.data_key(0, "/own/cmd_vel", "geometry_msgs/msg/Twist")
    with running_stack(
        tmp_path,
        "cv",
        "scenario1",
        "--mode",
        "realtime",
        "--vessel",
        "otter",
        "--ros2",
        "--cmd-vel",
        "--max-time",
        "40",
        "--no-rrd",
        "--no-report",
    ) as (p, endpoint):
        from shipsim.deploy.launcher import wait_for_port

        assert wait_for_port("127.0.0.1", int(endpoint.rsplit(":", 1)[1]), 60.0), p.stderr
        session = zenoh.open(BusConfig(mode="peer", connect=[endpoint]).build())
        try:
            odom: list = []
            session.declare_subscriber(
                wire.data_key(0, "/own/odom", "nav_msgs/msg/Odometry"),
                lambda s: odom.append(convert.deserialize(s.payload.to_bytes(), "nav_msgs/msg/Odometry")),
            )
            zid = str(session.info.zid())
            token = wire.endpoint_token(
                0, zid, 0, 1, "MP", "/", "teleop", "/own/cmd_vel", "geometry_msgs/msg/Twist", wire.RELIABLE_10
            )
            session.liveliness().declare_token(wire.node_token(0, zid, 0, "/", "teleop"))
            session.liveliness().declare_token(token)
            pub = session.declare_publisher(key)
            deadline = time.monotonic() + 90
            while not odom and time.monotonic() < deadline and p.poll() is None:
                time.sleep(0.2)
            assert odom, "no odometry from the run"
            twist = convert.serialize(T(linear=V(1.0, 0.0, 0.0), angular=V(0.0, 0.0, 0.15)), "geometry_msgs/msg/Twist")
            start = len(odom)
            for seq in range(1, 81):  # 8 s at 10 Hz
                pub.put(twist, attachment=wire.attachment(seq, time.time_ns(), wire.gid(token)))
                time.sleep(0.1)
            session.put(
                key, b"\x00\x01\x00\x00\x01", attachment=wire.attachment(81, time.time_ns(), wire.gid(token))
            )  # cut short
            session.put(key, twist)  # no attachment
            session.put(
                wire.data_key(0, "/ghost/cmd_vel", "geometry_msgs/msg/Twist"),
                twist,
                attachment=wire.attachment(1, time.time_ns(), wire.gid(token)),
            )
            time.sleep(1.0)
            replies = [
                codec.decode(r.ok.payload.to_bytes(), Health)
                for r in session.get(keys.health("cv", "ros2"), timeout=3.0)
                if r.ok is not None
            ]
        finally:
            session.close()
    assert replies, "the ros2 service answers its health"
    health = replies[0]
    assert health.details["cmd_vel"] >= 60 and health.details["cmd_vel_rejected"] == 3
    assert health.rejected >= 3
    moved = odom[start:]
    yaws = [2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) for m in moved]
    turned = math.remainder(yaws[-1] - yaws[0], 2 * math.pi)
    speeds = [m.twist.twist.linear.x for m in moved[len(moved) // 2 :]]
    assert np.mean(speeds) > 0.6, np.mean(speeds)  # under way at about the set-point
    assert turned > 0.4, turned  # counter-clockwise (to port) as angular.z > 0 asks
    rates = [m.twist.twist.angular.z for m in moved[len(moved) // 2 :]]
    assert np.mean(rates) == pytest.approx(0.15, abs=0.06)  # the yaw-rate set-point is held


# ----------------------------------------------------------------------------- bad usage


def _run(*args: str, tmp_path):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "shipsim", "run", *args, "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    "args, says",
    [
        (("--ros2", "233"), "domain id must be 0 .. 232"),
        (("--ros2", "--cmd-vel"), "--cmd-vel needs --ros2 and --mode realtime"),
        (("--cmd-vel", "--mode", "realtime"), "--cmd-vel needs --ros2"),
    ],
)
def test_bad_ros2_usage_is_exit_2_with_one_line(tmp_path, args, says):
    p = _run("scenario1", *args, tmp_path=tmp_path)
    assert p.returncode == 2 and says in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "logs").exists() and not any(tmp_path.iterdir())  # nothing started


def test_vessel_ids_that_are_not_ros_names_are_refused_with_ros2(tmp_path):
    from pathlib import Path

    import shipsim.services.world as world

    text = (Path(world.__file__).parent / "scenarios" / "scenario1.toml").read_text()
    assert 'id = "own"' in text
    bad = tmp_path / "dashed.toml"
    bad.write_text(text.replace('id = "own"', 'id = "own-1"'))
    p = _run(str(bad), "--ros2", tmp_path=tmp_path / "runs")
    assert p.returncode == 2 and "'own-1' is not a valid ROS 2 name" in p.stderr, p.stderr


def test_help_names_the_ros2_options():
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "shipsim", "run", "--help"], capture_output=True, text=True, timeout=60
    ).stdout
    assert "--ros2 [DOMAIN]" in out and "--cmd-vel" in out and "rmw_zenoh" in out
