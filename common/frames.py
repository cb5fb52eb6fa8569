"""shipsim's frames in ROS conventions (REP 103 / REP 105), for Foxglove and ROS 2.

May touch: nothing (math only).

shipsim (Fossen's convention) uses a north-east-down world frame and a forward-starboard-down
body frame: ``x`` north, ``y`` east, heading ``psi`` clockwise from north; a LiDAR bearing is
clockwise from the bow. ROS REP 103 (and Foxglove) use east-north-up and forward-left-up:

- world (``world``, ENU): ``X = y_ned`` (east), ``Y = x_ned`` (north), ``Z = -z_ned`` (up);
- body (the vessel id, FLU): ``x = bx`` (forward), ``y = -by`` (port), ``z = -bz`` (up);
- attitude: roll ``phi`` stays, pitch becomes ``-theta`` (nose up is positive in both, but
  about opposite y axes), yaw ``pi/2 - psi`` counter-clockwise from east (REP 105 ``map``);
- a bearing ``b`` clockwise from the bow is the angle ``-b`` counter-clockwise from the
  body's x axis.
"""

from __future__ import annotations

import math


def world_point(x: float, y: float, z: float = 0.0) -> tuple[float, float, float]:
    """A world point NED (m) in ENU (m)."""
    return y, x, -z


def body_point(bx: float, by: float, bz: float = 0.0) -> tuple[float, float, float]:
    """A body point forward-starboard-down (m) in forward-left-up (m)."""
    return bx, -by, -bz


def yaw(psi: float) -> float:
    """Heading clockwise from north (rad) as yaw counter-clockwise from east (rad)."""
    return math.pi / 2 - psi


def bearing_angle(b: float) -> float:
    """A bearing clockwise from the bow (rad) as an angle counter-clockwise from body x (rad)."""
    return -b


def quaternion(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The attitude (roll phi, pitch theta, heading psi of NED/FRD, rad) as the ENU/FLU
    quaternion (x, y, z, w): z-y-x rotation by yaw = pi/2 - psi, pitch = -theta, roll = phi."""
    r, p, y = phi / 2, -theta / 2, yaw(psi) / 2
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )
