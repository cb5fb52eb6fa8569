"""The ROS 2 service: every vessel a ROS 2 node on the run's Zenoh network, as rmw_zenoh writes it.

May touch: its :class:`~shipsim.common.host.ComponentIO` (in: ``world/fleet`` at start,
``vessel/<vid>/state``, ``vessel/<vid>/scan``; out: ``vessel/<vid>/setpoint`` when commands
are on), rmw_zenoh's keys of the ROS 2 domain it is given (``<domain>/...`` data and
``@ros2_lv/<domain>/...`` liveliness tokens), through the raw publishers, subscriptions and
tokens of its IO. No physics: :mod:`.convert` and :mod:`.wire` are pure.

Per vessel ``<vid>`` a node ``/<vid>`` publishes ``/<vid>/scan`` (sensor_msgs/LaserScan,
SensorDataQoS), ``/<vid>/odom`` (nav_msgs/Odometry), ``/tf`` (map -> ``<vid>/base_link``)
and, for a LiDAR mounted off the body origin, ``/tf_static`` (``<vid>/base_link`` ->
``<vid>/lidar``, transient local); a node ``/shipsim`` publishes ``/clock`` (simulation
time, once per new state time). With commands on (realtime) each vessel's node also
subscribes to ``/<vid>/cmd_vel`` (geometry_msgs/Twist) and hands it on as a SetPoint for the
autonomy in set-point mode. A malformed command, one without a valid attachment, or one for
a vessel that is not in the run is rejected, counted in health and logged at a bounded rate.
"""

from __future__ import annotations

import time

from shipsim.common import keys
from shipsim.common.component import Component, StartFailure, for_vessel
from shipsim.common.messages import Fleet, LidarScan, SetPoint, VesselState

from . import convert, wire

CLOCK_NODE = "shipsim"


class _Publisher:
    """One ROS 2 publisher: its data key, liveliness token, GID and sequence numbers (from 1)."""

    def __init__(
        self, io, domain: int, zid: str, nid: int, eid: int, node: str, topic: str, ros_type: str, qos: wire.QoS
    ) -> None:
        self.ros_type = ros_type
        self.key = wire.data_key(domain, topic, ros_type)
        self.token = wire.endpoint_token(domain, zid, nid, eid, "MP", "/", node, topic, ros_type, qos)
        self.gid = wire.gid(self.token)
        self.seq = 0
        self.pub = io.raw_publisher(
            self.key,
            reliable=qos.reliability == wire.RELIABLE,
            block=False,
            express=False,
            cache=qos.depth if qos.durability == wire.TRANSIENT_LOCAL else None,
        )
        io.declare_token(self.token)

    def put(self, message) -> None:
        self.seq += 1
        self.pub.put(convert.serialize(message, self.ros_type), wire.attachment(self.seq, time.time_ns(), self.gid))


class Ros2Bridge(Component):
    """Parameters
    ----------
    domain : int
        ROS 2 domain id (``ROS_DOMAIN_ID``), 0 .. 232.
    commands : bool
        Take ``/<vid>/cmd_vel`` (realtime, the autonomy in set-point mode).
    """

    name = "ros2"

    def __init__(self, domain: int = 0, *, commands: bool = False) -> None:
        if not 0 <= domain <= 232:
            raise ValueError(f"ROS 2 domain id must be 0 .. 232, got {domain}")
        self.domain = domain
        self.commands = commands
        self.counts = {"cmd_vel": 0, "cmd_vel_rejected": 0}

    def start(self, io) -> None:
        self.io = io
        self.zid = io.session_id
        if self.zid is None:
            raise StartFailure("ros2 needs a Zenoh session (shipsim run --ros2 implies one)", status=2)
        self.vids: list[str] = []
        self.last_clock = -1.0
        self.scan_pub, self.odom_pub, self.tf_pub, self.setpoint_pub = {}, {}, {}, {}
        # The fleet says which nodes there are: published once by the world as it starts (in a
        # composed run after this component), asked for when the world comes alive (a ros2
        # service started after it).
        io.subscribe(keys.fleet(io.run), Fleet, lambda key, fleet: self._setup(fleet))
        io.watch_liveliness(keys.alive(io.run, "world"), self._on_world)
        io.set_details(
            lambda: (
                dict(self.counts)
                | {"domain": self.domain, "commands": self.commands, "nodes": len(self.vids) + (1 if self.vids else 0)}
            )
        )

    def _on_world(self, key: str, alive: bool) -> None:
        if alive and not self.vids:
            for fleet in self.io.query(keys.fleet(self.io.run), Fleet, timeout=2.0)[:1]:
                self._setup(fleet)

    def _setup(self, fleet: Fleet) -> None:
        """Declare every node, publisher and subscription of the fleet (once)."""
        if self.vids:
            return
        io, zid, d = self.io, self.zid, self.domain
        bad = [p for v in fleet.vessels if (p := wire.ros_name_problem(v.vessel_id))]
        if bad:
            raise ValueError(f"vessel ids must be ROS 2 names: {'; '.join(bad)}")
        self.vids = [v.vessel_id for v in fleet.vessels]
        self.lidars = {v.vessel_id: v.lidar for v in fleet.vessels}
        ids = iter(range(1 << 30))  # rmw_zenoh: node and entity ids from one counter per context
        static = []
        for vid in self.vids:
            nid = next(ids)
            io.declare_token(wire.node_token(d, zid, nid, "/", vid))
            self.scan_pub[vid] = _Publisher(
                io, d, zid, nid, next(ids), vid, f"/{vid}/scan", "sensor_msgs/msg/LaserScan", wire.SENSOR_DATA
            )
            self.odom_pub[vid] = _Publisher(
                io, d, zid, nid, next(ids), vid, f"/{vid}/odom", "nav_msgs/msg/Odometry", wire.RELIABLE_10
            )
            self.tf_pub[vid] = _Publisher(io, d, zid, nid, next(ids), vid, "/tf", "tf2_msgs/msg/TFMessage", wire.TF)
            mine = convert.tf_static(0.0, {vid: self.lidars[vid]})
            if mine is not None:  # transient local: a late subscriber still gets it
                _Publisher(io, d, zid, nid, next(ids), vid, "/tf_static", "tf2_msgs/msg/TFMessage", wire.STATIC).put(
                    mine
                )
                static.append(vid)
            if self.commands:
                io.declare_token(
                    wire.endpoint_token(
                        d,
                        zid,
                        nid,
                        next(ids),
                        "MS",
                        "/",
                        vid,
                        f"/{vid}/cmd_vel",
                        "geometry_msgs/msg/Twist",
                        wire.RELIABLE_10,
                    )
                )
                self.setpoint_pub[vid] = io.publisher(keys.setpoint(io.run, vid), SetPoint)
            io.subscribe(keys.state(io.run, vid), VesselState, self._on_state, check=for_vessel(vid))
            io.subscribe(keys.scan(io.run, vid), LidarScan, self._on_scan, check=for_vessel(vid))
        nid = next(ids)
        io.declare_token(wire.node_token(d, zid, nid, "/", CLOCK_NODE))
        self.clock_pub = _Publisher(
            io, d, zid, nid, next(ids), CLOCK_NODE, "/clock", "rosgraph_msgs/msg/Clock", wire.CLOCK
        )
        if self.commands:  # every vessel's cmd_vel, so a command for an unknown one is seen and counted
            dds, type_hash = wire.TYPES["geometry_msgs/msg/Twist"]
            io.subscribe_attached(f"{d}/*/cmd_vel/{dds}/{type_hash}", self._on_cmd_vel)
        io.log.info(
            "ROS 2 domain %d (rmw_zenoh, session %s): nodes %s and /%s; LiDAR frames on /tf_static: %s; cmd_vel %s",
            d,
            zid,
            ", ".join(f"/{v}" for v in self.vids),
            CLOCK_NODE,
            ", ".join(static) or "none",
            "in" if self.commands else "off",
        )

    def _on_state(self, key: str, s: VesselState) -> None:
        if s.stamp > self.last_clock:
            self.last_clock = s.stamp
            self.clock_pub.put(convert.clock(s.stamp))
        self.odom_pub[s.vessel_id].put(convert.odometry(s))
        self.tf_pub[s.vessel_id].put(convert.tf([s]))

    def _on_scan(self, key: str, scan: LidarScan) -> None:
        cfg = self.lidars[scan.vessel_id]
        self.scan_pub[scan.vessel_id].put(
            convert.laser_scan(scan, convert.lidar_frame(scan.vessel_id, cfg), 1.0 / cfg.rate)
        )

    def _reject(self, key: str, reason: str) -> None:
        self.counts["cmd_vel_rejected"] += 1
        self.io.counters.error(f"{key}: {reason}")
        self.io.reject_log(f"rejected cmd_vel on {key}: {reason}")

    def _on_cmd_vel(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        vid = key.split("/")[1]
        if vid not in self.setpoint_pub:  # includes a command before the fleet is known
            return self._reject(key, f"no vessel {vid!r} in this run")
        try:
            if attachment is None:
                raise ValueError("no attachment (rmw_zenoh sends one with every sample)")
            wire.parse_attachment(attachment)
            twist = convert.deserialize(payload, "geometry_msgs/msg/Twist")
            pub = self.setpoint_pub[vid]
            msg = convert.setpoint(twist, vid, max(self.last_clock, 0.0), pub.next_seq())
        except Exception as exc:  # a malformed CDR raises whatever rosbags meets; all are bad input
            return self._reject(key, f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"[:300])
        self.counts["cmd_vel"] += 1
        self.io.counters.add("received")
        pub.put(msg)
