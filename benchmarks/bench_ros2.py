"""ROS 2 over rmw_zenoh: what publishing every vessel as a ROS 2 node costs a lockstep run.

``python -m benchmarks.bench_ros2 [--quick]`` (needs the ``ros2`` extra)

Entries, each measured in this process against a baseline of this run:
- ``ros2_compose_overhead``: wall s per simulated s of a composed lockstep run on Zenoh (a
  router session here, ``run_composed(publish=...)``) with the ``ros2`` component, against
  the same run without it; ``ratio`` < 1 is the slowdown.
- ``ros2_convert_us``: CPU per state of the conversion and CDR encoding (Odometry + TFMessage
  + Clock) and per scan (LaserScan, 360 rays), against msgpack-encoding the same shipsim
  messages (the codec every message pays anyway).
Full: scenario1 with both vessels, three runs each (median); ``--quick``: the ONRT, one run.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from benchmarks.common import emit, machine, per_call_us


def composed(scenario: str, vessel: str, endpoint: str, with_ros2: bool) -> float:
    from shipsim import sim
    from shipsim.common.zenoh_config import BusConfig
    from shipsim.deploy.composed import RunSettings, run_composed
    from shipsim.services.ros2.component import Ros2Bridge

    s = sim.load_scenario(scenario, vessel)
    extra = [Ros2Bridge(0)] if with_ros2 else []
    r = run_composed(RunSettings(scenario=s), "bench-ros2", publish=BusConfig(connect=[endpoint]), extra=extra)
    return r.summary["wall_time_s"] / r.summary["sim_time_s"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import zenoh

    from shipsim.common import codec
    from shipsim.common.messages import LidarScan, VesselState
    from shipsim.common.zenoh_config import BusConfig
    from shipsim.deploy.launcher import free_port
    from shipsim.services.ros2 import convert

    emit("machine", "info", 0, "", params=machine())
    state = VesselState(
        stamp=12.3,
        vessel_id="own",
        kind="onrt",
        x=10.0,
        y=4.0,
        psi=0.3,
        u=1.1,
        r=0.02,
        actuators={"kind": "rudder_shaft", "rudder_angle": 0.1, "shaft_speed": 56.0},
    )
    scan = LidarScan(
        stamp=12.3,
        vessel_id="own",
        angle_first=np.pi,
        angle_increment=-np.pi / 180,
        range_min=0.2,
        range_max=40.0,
        ranges=np.linspace(1, 40, 360).astype(np.float32),
    )

    def ros_state():
        convert.serialize(convert.odometry(state), "nav_msgs/msg/Odometry")
        convert.serialize(convert.tf([state]), "tf2_msgs/msg/TFMessage")
        convert.serialize(convert.clock(state.stamp), "rosgraph_msgs/msg/Clock")

    for what, ros, ours in (
        ("state", ros_state, lambda: codec.encode(state)),
        (
            "scan",
            lambda: convert.serialize(convert.laser_scan(scan, "own/base_link", 0.1), "sensor_msgs/msg/LaserScan"),
            lambda: codec.encode(scan),
        ),
    ):
        r, o = per_call_us(ros, number=200), per_call_us(ours, number=200)
        emit("ros2_convert_us", "cpu_us_per_message", r, "us", baseline=o, params={"message": what})

    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = zenoh.open(BusConfig(mode="router", listen=[endpoint]).build())
    try:
        cases = [("scenario1", "onrt")] if args.quick else [("scenario1", "onrt"), ("scenario1", "otter")]
        repeat = 1 if args.quick else 3
        composed("scenario1", "otter", endpoint, True)  # compile the kernels once, outside the timings
        for scenario, vessel in cases:
            without = statistics.median(composed(scenario, vessel, endpoint, False) for _ in range(repeat))
            with_ros2 = statistics.median(composed(scenario, vessel, endpoint, True) for _ in range(repeat))
            emit(
                "ros2_compose_overhead",
                "wall_per_sim_s",
                with_ros2,
                "s/s",
                baseline=without,
                params={
                    "scenario": scenario,
                    "vessel": vessel,
                    "runs": repeat,
                    "real_time_factor_with_ros2": round(1 / with_ros2, 1),
                    "real_time_factor_without": round(1 / without, 1),
                },
            )
    finally:
        router.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
