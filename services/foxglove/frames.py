"""shipsim's frames in ROS conventions, for Foxglove: the pure functions of
:mod:`shipsim.common.frames` (shared with the ROS 2 service), re-exported here.

May touch: nothing (math only).
"""

from shipsim.common.frames import bearing_angle, body_point, quaternion, world_point, yaw

__all__ = ["bearing_angle", "body_point", "quaternion", "world_point", "yaw"]
