"""An outside LiDAR for shipsim, written against the published JSON Schemas alone.

It imports nothing from shipsim: only eclipse-zenoh, msgpack and numpy (through
``outside.py`` beside it), exactly what a team would write to put a real sensor driver, or
another simulator, on the bus (in any language: nothing here is Python-specific). It

1. asks the world service for ``shipsim/<run>/world/geometry`` (schema
   ``shipsim.WorldGeometry/1``: polygons with their vertices, circles with centre and
   radius) and ``shipsim/<run>/world/fleet`` (``shipsim.Fleet/1``: the vessel's LiDAR
   settings, used when present);
2. answers each ``shipsim/<run>/vessel/<vid>/state`` (``shipsim.VesselState/1``) with a
   ``shipsim/<run>/vessel/<vid>/scan`` (``shipsim.LidarScan/1``) cast against that world:
   ray k at bearing fov/2 - k R from the bow, positive to starboard; +inf for no return
   within range_max, -inf nearer than range_min; ranges as float32 (as a ROS LaserScan has
   them), stamped with the state's stamp.

Other vessels are not seen (enough for a world with one vessel, such as scenario1).
``--buoy X,Y,R`` adds a round obstacle that only this sensor sees.

    python examples/scan_publisher.py --run demo --vessel own --connect tcp/127.0.0.1:7450 &
    shipsim run scenario1 --mode realtime --without lidar --router-port 7450 --run-id demo
"""

from __future__ import annotations

import math
import sys

import numpy as np

from outside import Latest, arguments, array, encode, encoding, fetch, open_session, stop_on_signals


def world_of(geometry: dict) -> tuple[np.ndarray, np.ndarray]:
    """Polygon edges (E, 4: x1 y1 x2 y2) and circles (C, 3: x y r) of a WorldGeometry map."""
    edges, circles = [], []
    for ob in geometry["obstacles"]:
        if ob["shape"] == "polygon":
            v = array(ob["vertices"])  # exterior ring, first vertex not repeated
            edges.append(np.hstack([v, np.roll(v, -1, axis=0)]))
        elif ob["shape"] == "circle":
            circles.append((ob["center"]["x"], ob["center"]["y"], ob["radius"]))
    return (np.vstack(edges) if edges else np.zeros((0, 4))), np.array(circles, dtype=float).reshape(-1, 3)


class Sensor:
    """The LiDAR settings (a ``lidar`` map of a Fleet's vessel, or these defaults)."""

    def __init__(self, cfg: dict | None = None) -> None:
        cfg = cfg or {}
        self.fov = cfg.get("fov", 2 * math.pi)
        self.resolution = cfg.get("resolution", math.pi / 180)
        self.range_min = cfg.get("range_min", 0.2)
        self.range_max = cfg.get("range_max", 30.0)
        self.rate = cfg.get("rate", 10.0)
        self.mount = (cfg.get("mount_x", 0.0), cfg.get("mount_y", 0.0))
        n = round(self.fov / self.resolution)
        full = abs(self.fov - 2 * math.pi) < 1e-9
        self.bearings = self.fov / 2 - np.arange(n if full else n + 1) * self.resolution

    def scan(self, edges: np.ndarray, circles: np.ndarray, x: float, y: float, psi: float) -> np.ndarray:
        """Ranges from a hull at (x north, y east, heading psi), m."""
        c, s = math.cos(psi), math.sin(psi)
        ox, oy = x + self.mount[0] * c - self.mount[1] * s, y + self.mount[0] * s + self.mount[1] * c
        dx, dy = np.cos(psi + self.bearings)[:, None], np.sin(psi + self.bearings)[:, None]
        best = np.full(len(self.bearings), np.inf)
        if len(edges):  # ray o + t d against segment p + u (q - p): t >= 0, 0 <= u <= 1
            px, py, ex, ey = edges[:, 0], edges[:, 1], edges[:, 2] - edges[:, 0], edges[:, 3] - edges[:, 1]
            den = dx * ey - dy * ex
            wx, wy = px - ox, py - oy
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (wx * ey - wy * ex) / den
                u = (wx * dy - wy * dx) / den
            hit = (den != 0) & (t >= 0) & (u >= -1e-12) & (u <= 1 + 1e-12)
            best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
        if len(circles):  # |o + t d - c| = r: the nearest root t >= 0 (from inside: the exit)
            fx, fy, r = ox - circles[:, 0], oy - circles[:, 1], circles[:, 2]
            b = fx * dx + fy * dy
            disc = b * b - (fx * fx + fy * fy - r * r)
            root = np.sqrt(np.maximum(disc, 0.0))
            near, far = -b - root, -b + root
            t = np.where(near >= 0, near, np.where(far >= 0, far, np.inf))
            best = np.minimum(best, np.where(disc >= 0, t, np.inf).min(axis=1))
        best[best > self.range_max] = np.inf
        best[best < self.range_min] = -np.inf
        return best


def main(argv: list[str] | None = None) -> int:
    p = arguments(__doc__.splitlines()[0])
    p.add_argument(
        "--buoy",
        action="append",
        default=[],
        metavar="X,Y,R",
        help="one more round obstacle only this sensor sees (north, east, radius, m), repeatable: "
        "to try the autonomy on what the world does not have",
    )
    args = p.parse_args(argv)
    try:
        buoys = [tuple(float(v) for v in b.split(",")) for b in args.buoy]
        if any(len(b) != 3 or not b[2] > 0 for b in buoys):
            raise ValueError
    except ValueError:
        p.error("--buoy takes X,Y,R in metres, R > 0")
    stop = stop_on_signals()
    session = open_session(args.connect, stop)
    if session is None:
        return 0
    base = f"shipsim/{args.run}"
    try:
        geometry = fetch(session, f"{base}/world/geometry", "shipsim.WorldGeometry/1", stop)
        fleet = fetch(session, f"{base}/world/fleet", "shipsim.Fleet/1", stop)
        if geometry is None or fleet is None:
            return 0
        mine = [v["lidar"] for v in fleet["vessels"] if v["vessel_id"] == args.vessel]
        sensor = Sensor(mine[0] if mine else None)
        edges, circles = world_of(geometry)
        circles = np.vstack([circles, np.array(buoys, dtype=float).reshape(-1, 3)])
        print(
            f"scan_publisher: {len(geometry['obstacles'])} obstacles (+{len(buoys)} buoys), "
            f"{len(sensor.bearings)} rays, "
            f"range {sensor.range_min:g}..{sensor.range_max:g} m",
            file=sys.stderr,
            flush=True,
        )
        states = Latest(session, f"{base}/vessel/{args.vessel}/state")
        pub = session.declare_publisher(f"{base}/vessel/{args.vessel}/scan", encoding=encoding("shipsim.LidarScan/1"))
        seq = 0
        while not stop.is_set():
            state = states.wait(0.5)  # scan in this thread, not in Zenoh's
            if state is None:
                continue
            ranges = sensor.scan(edges, circles, state["x"], state["y"], state["psi"]).astype("<f4")
            pub.put(
                encode(
                    {
                        "schema": "shipsim.LidarScan/1",
                        "stamp": state["stamp"],
                        "seq": seq,
                        "vessel_id": args.vessel,
                        "angle_first": sensor.fov / 2,
                        "angle_increment": -sensor.resolution,
                        "range_min": sensor.range_min,
                        "range_max": sensor.range_max,
                        "ranges": {"dtype": "<f4", "shape": [len(ranges)], "data": ranges.tobytes()},
                    }
                )
            )
            seq += 1
            stop.wait(1.0 / sensor.rate)  # at most the sensor's rate
        states.undeclare()
        pub.undeclare()
    finally:
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
