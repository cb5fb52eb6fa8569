"""shipsim's messages as ROS 2 messages in CDR, and a ROS 2 ``Twist`` as a shipsim SetPoint.

May touch: rosbags' type store (message definitions shipped in the package: nothing is
fetched), :mod:`shipsim.common.frames`. Pure.

Frames (REP 103, REP 105): the world is ``map``, ENU (x east, y north, z up; yaw
``pi/2 - psi`` counter-clockwise from east); each vessel's body is ``<vid>/base_link``,
FLU (x forward, y port, z up). Twists are in the body frame (``child_frame_id``), so a
starboard turn (shipsim's r > 0) is ``angular.z < 0``.

LaserScan: shipsim's ray k is at bearing ``angle_first + k * angle_increment`` clockwise from
the bow (``fov/2 - k R``); the same ray in FLU is at ``-(fov/2 - k R) = -fov/2 + k R``
counter-clockwise, so ``angle_min = -angle_first``, ``angle_increment = -angle_increment``
(``+R``) and the ranges keep shipsim's order: ray 0 is the starboard end of the scan. A
LiDAR mounted off the body origin has its own frame ``<vid>/lidar`` (on ``/tf_static``).
Header stamps are simulation time.
"""

from __future__ import annotations

import math

import numpy as np
from rosbags.typesys import Stores, get_typestore

from shipsim.common import frames
from shipsim.common.messages import LidarConfig, LidarScan, SetPoint, VesselState

#: Jazzy's definitions (the hashes of :data:`.wire.TYPES` are Jazzy's, Kilted's and Rolling's).
STORE = get_typestore(Stores.ROS2_JAZZY)
_T = STORE.types
Time = _T["builtin_interfaces/msg/Time"]
Header = _T["std_msgs/msg/Header"]
Vector3 = _T["geometry_msgs/msg/Vector3"]
Quaternion = _T["geometry_msgs/msg/Quaternion"]
Point = _T["geometry_msgs/msg/Point"]

MAP = "map"


def base_link(vid: str) -> str:
    """The body frame of a vessel."""
    return f"{vid}/base_link"


def lidar_frame(vid: str, lidar: LidarConfig) -> str:
    """The frame of a vessel's LiDAR: its body frame when mounted at the body origin."""
    return base_link(vid) if lidar.mount_x == 0 and lidar.mount_y == 0 else f"{vid}/lidar"


def stamp(t: float):
    """Simulation time (s) as ``builtin_interfaces/Time``."""
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def serialize(message, ros_type: str) -> bytes:
    """CDR (little-endian, with the 4-byte encapsulation header ``00 01 00 00``)."""
    return bytes(STORE.serialize_cdr(message, ros_type))


def deserialize(payload: bytes, ros_type: str):
    """A ROS 2 message from CDR; raises on a malformed payload."""
    return STORE.deserialize_cdr(payload, ros_type)


def _pose(s: VesselState):
    x, y, z = frames.world_point(s.x, s.y, s.z)
    qx, qy, qz, qw = frames.quaternion(s.phi, s.theta, s.psi)
    return Point(x=x, y=y, z=z), Quaternion(x=qx, y=qy, z=qz, w=qw)


def laser_scan(scan: LidarScan, frame_id: str, scan_time: float):
    """``sensor_msgs/LaserScan`` of a shipsim scan (see the module docstring)."""
    n = len(scan.ranges)
    inc = -scan.angle_increment
    a0 = -scan.angle_first
    return _T["sensor_msgs/msg/LaserScan"](
        header=Header(stamp=stamp(scan.stamp), frame_id=frame_id),
        angle_min=a0,
        angle_max=a0 + (n - 1) * inc,
        angle_increment=inc,
        time_increment=0.0,
        scan_time=scan_time,
        range_min=scan.range_min,
        range_max=scan.range_max,
        ranges=np.asarray(scan.ranges, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def odometry(s: VesselState):
    """``nav_msgs/Odometry``: the pose in ``map`` (ENU), the twist in ``<vid>/base_link`` (FLU)."""
    position, orientation = _pose(s)
    M = _T
    cov = np.zeros(36, dtype=np.float64)  # ground truth
    return M["nav_msgs/msg/Odometry"](
        header=Header(stamp=stamp(s.stamp), frame_id=MAP),
        child_frame_id=base_link(s.vessel_id),
        pose=M["geometry_msgs/msg/PoseWithCovariance"](
            pose=M["geometry_msgs/msg/Pose"](position=position, orientation=orientation), covariance=cov
        ),
        twist=M["geometry_msgs/msg/TwistWithCovariance"](
            twist=M["geometry_msgs/msg/Twist"](
                linear=Vector3(*frames.body_point(s.u, s.v, s.w)), angular=Vector3(*frames.body_point(s.p, s.q, s.r))
            ),
            covariance=cov.copy(),
        ),
    )


def _transform(t: float, parent: str, child: str, xyz, q):
    M = _T
    return M["geometry_msgs/msg/TransformStamped"](
        header=Header(stamp=stamp(t), frame_id=parent),
        child_frame_id=child,
        transform=M["geometry_msgs/msg/Transform"](translation=Vector3(*xyz), rotation=Quaternion(*q)),
    )


def tf(states: list[VesselState]):
    """``tf2_msgs/TFMessage``: ``map`` -> ``<vid>/base_link`` of each state."""
    out = []
    for s in states:
        position, q = _pose(s)
        out.append(
            _transform(s.stamp, MAP, base_link(s.vessel_id), (position.x, position.y, position.z), (q.x, q.y, q.z, q.w))
        )
    return _T["tf2_msgs/msg/TFMessage"](transforms=out)


def tf_static(t: float, lidars: dict[str, LidarConfig]):
    """``tf2_msgs/TFMessage`` for ``/tf_static``: ``<vid>/base_link`` -> ``<vid>/lidar`` of
    every LiDAR mounted off its body origin (None if there is none)."""
    out = [
        _transform(
            t, base_link(vid), lidar_frame(vid, cfg), frames.body_point(cfg.mount_x, cfg.mount_y), (0.0, 0.0, 0.0, 1.0)
        )
        for vid, cfg in lidars.items()
        if lidar_frame(vid, cfg) != base_link(vid)
    ]
    return _T["tf2_msgs/msg/TFMessage"](transforms=out) if out else None


def clock(t: float):
    """``rosgraph_msgs/Clock`` at simulation time ``t``, s."""
    return _T["rosgraph_msgs/msg/Clock"](clock=stamp(t))


def setpoint(twist, vid: str, t: float, seq: int) -> SetPoint:
    """A ``geometry_msgs/Twist`` (body FLU) as a SetPoint: ``linear.x`` the speed set-point,
    ``angular.z`` (counter-clockwise) the yaw-rate set-point, clockwise in shipsim. Raises
    ValueError (pydantic's ValidationError is one) for a value that is not finite or out of
    range."""
    u, r = float(twist.linear.x), -float(twist.angular.z)
    if not (math.isfinite(u) and math.isfinite(r)):
        raise ValueError(f"cmd_vel not finite: linear.x={twist.linear.x}, angular.z={twist.angular.z}")
    return SetPoint(stamp=t, seq=seq, vessel_id=vid, speed=u, yaw_rate=r)
