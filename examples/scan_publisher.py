"""An outside LiDAR for shipsim, written against the published JSON Schemas alone.

It imports nothing from shipsim: only eclipse-zenoh and msgpack (and numpy for the bytes),
exactly what a team would write to put a real sensor driver, or another simulator, on the
bus. It listens to ``shipsim/<run>/vessel/<vid>/state`` (schema shipsim.VesselState/1) and
answers each state with a ``shipsim/<run>/vessel/<vid>/scan`` (schema shipsim.LidarScan/1)
of a world with one round buoy, at most ``--rate`` times a second.

    python examples/scan_publisher.py --run RUN --vessel own --connect tcp/127.0.0.1:7447 \\
        --buoy 60,0,3

Use it with ``shipsim run SCENARIO --mode realtime --without lidar``.
"""

import argparse
import json
import math
import signal
import threading

import msgpack
import numpy as np
import zenoh

ENCODING = "application/msgpack;shipsim.LidarScan/1"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", required=True)
    p.add_argument("--vessel", required=True)
    p.add_argument("--connect", required=True, help="zenoh router endpoint, e.g. tcp/127.0.0.1:7447")
    p.add_argument("--buoy", default="60,0,3", help="x,y,radius of the one obstacle this sensor sees, m")
    p.add_argument("--rate", type=float, default=10.0, help="scans per second at most")
    args = p.parse_args()
    bx, by, br = (float(v) for v in args.buoy.split(","))

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    session = None
    while session is None and not stop.is_set():  # the router may not be up yet: keep trying
        try:
            session = zenoh.open(conf)
        except zenoh.ZError:
            stop.wait(0.5)
    if session is None:
        return
    latest = {}
    sub = session.declare_subscriber(f"shipsim/{args.run}/vessel/{args.vessel}/state",
                                     lambda s: latest.update(state=msgpack.unpackb(s.payload.to_bytes())))
    pub = session.declare_publisher(f"shipsim/{args.run}/vessel/{args.vessel}/scan", encoding=zenoh.Encoding(ENCODING))
    n = 360
    bearings = math.pi - np.arange(n) * (2 * math.pi / n)  # ray k at fov/2 - k R
    seq = 0
    try:
        while not stop.is_set():
            state = latest.get("state")
            if state is not None:
                a = state["psi"] + bearings
                dx, dy = np.cos(a), np.sin(a)
                fx, fy = state["x"] - bx, state["y"] - by  # ray-circle intersection
                b = fx * dx + fy * dy
                disc = b * b - (fx * fx + fy * fy - br * br)
                t = -b - np.sqrt(np.maximum(disc, 0.0))
                ranges = np.where((disc >= 0) & (t > 0) & (t <= 30.0), t, np.inf).astype("<f4")
                pub.put(msgpack.packb({
                    "schema": "shipsim.LidarScan/1", "stamp": state["stamp"], "seq": seq,
                    "vessel_id": args.vessel, "angle_first": math.pi, "angle_increment": -2 * math.pi / n,
                    "range_min": 0.2, "range_max": 30.0,
                    "ranges": {"dtype": "<f4", "shape": [n], "data": ranges.tobytes()},
                }, use_bin_type=True))
                seq += 1
            stop.wait(1.0 / args.rate)
    finally:
        sub.undeclare()
        pub.undeclare()
        session.close()


if __name__ == "__main__":
    main()
