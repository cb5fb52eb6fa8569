"""Codec cost per message: msgpack with raw array bytes vs rosbridge-style JSON.

Run: ``python -m benchmarks.bench_codec``. The baseline is what rosbridge does with a
sensor_msgs/LaserScan: the message as a JSON object with the ranges as a list of numbers
(inf as null, since JSON has no infinity), encoded and decoded with the standard library.
"""

from __future__ import annotations

import json
import math

import numpy as np

from benchmarks.common import emit, machine, per_call_us
from shipsim.common import codec
from shipsim.common.messages import ActuatorCommand, LidarScan, RudderShaft, TwinShaft, VesselState


def _scan(n: int) -> LidarScan:
    ranges = np.linspace(0.5, 40.0, n).astype("<f4")
    ranges[::5] = np.inf
    return LidarScan(
        stamp=12.3,
        seq=42,
        vessel_id="otter1",
        angle_first=math.pi,
        angle_increment=-2 * math.pi / n,
        range_min=0.1,
        range_max=50.0,
        ranges=ranges,
    )


def _rosbridge_json(scan: LidarScan) -> str:
    return json.dumps(
        {
            "op": "publish",
            "topic": "/scan",
            "msg": {
                "header": {"stamp": {"secs": int(scan.stamp), "nsecs": int(scan.stamp % 1 * 1e9)}, "frame_id": "lidar"},
                "angle_min": scan.angle_first,
                "angle_increment": scan.angle_increment,
                "range_min": scan.range_min,
                "range_max": scan.range_max,
                "ranges": [None if math.isinf(r) else float(r) for r in scan.ranges.tolist()],
            },
        }
    )


def main() -> None:
    print(json.dumps({"machine": machine()}), flush=True)
    for n in (360, 720, 3600):
        s = _scan(n)
        payload = codec.encode(s)
        ours = per_call_us(lambda: codec.decode(codec.encode(s), LidarScan), number=2000)
        base = per_call_us(lambda: json.loads(_rosbridge_json(s)), number=300)
        emit(
            "codec.lidar_scan",
            "encode_decode",
            ours,
            "us",
            baseline=base,
            params={
                "rays": n,
                "bytes": len(payload),
                "json_bytes": len(_rosbridge_json(s)),
                "baseline": "rosbridge-style JSON",
            },
        )
    for name, msg in {
        "state": VesselState(
            stamp=1.0,
            vessel_id="otter1",
            kind="otter",
            x=1.0,
            y=2.0,
            psi=0.3,
            actuators=TwinShaft(shaft_speed_port=50.0, shaft_speed_starboard=40.0),
        ),
        "command": ActuatorCommand(
            stamp=1.0, vessel_id="onrt1", actuators=RudderShaft(rudder_angle=0.2, shaft_speed=56.34)
        ),
    }.items():
        us = per_call_us(lambda: codec.decode(codec.encode(msg), type(msg)), number=5000)
        emit(f"codec.{name}", "encode_decode", us, "us", params={"bytes": len(codec.encode(msg))})


if __name__ == "__main__":
    main()
