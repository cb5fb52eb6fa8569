"""``shipsim report RUN``: the paper's figures, rebuilt from a run's recording alone.

May touch: ``RUN/recording.mcap`` (read), ``RUN/report/*.png`` (written), matplotlib.

- ``trajectory.png``: the track over the map accumulated from the LiDAR hits, with the
  waypoints and goal, and the obstacles' true outlines (paper Figs. 9a, 10a, 12);
- ``min_distance.png``: minimum LiDAR range and ground-truth clearance against time
  (Figs. 9b, 10b, 13);
- ``heading.png``: desired against actual heading (Figs. 11, 14);
- ``actuators.png``: rudder and shaft speeds against time.
North is up and east to the right in the map.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from shipsim.common import codec
from shipsim.common.exit_status import ExitStatus
from shipsim.common.geometry import scan_hits_world
from shipsim.common.messages import (CircleObstacle, Clearance, Guidance, LidarScan, Mission, VesselState,
                                     WorldGeometry)

from shipsim.common.mcapfile import read

EXIT_USAGE = ExitStatus.USAGE


def load(run_dir: Path) -> dict:
    """Decode the messages of a recording that the figures need, by vessel."""
    data: dict = {"geometry": None, "missions": {}, "states": defaultdict(dict), "scans": defaultdict(dict),
                  "guidance": defaultdict(list), "clearance": defaultdict(list)}
    for m in read(run_dir / "recording.mcap"):
        try:
            msg = codec.decode(m.data)
        except codec.DecodeError:
            continue
        if isinstance(msg, WorldGeometry):
            data["geometry"] = msg
        elif isinstance(msg, Mission):
            data["missions"][msg.vessel_id] = msg
        elif isinstance(msg, VesselState):
            data["states"][msg.vessel_id][msg.stamp] = msg
        elif isinstance(msg, LidarScan):
            data["scans"][msg.vessel_id][msg.stamp] = msg
        elif isinstance(msg, Guidance):
            data["guidance"][msg.vessel_id].append(msg)
        elif isinstance(msg, Clearance):
            data["clearance"][msg.vessel_id].append(msg)
    return data


def lidar_map(states: dict, scans: dict, every: int = 5) -> np.ndarray:
    """World points (north, east) of the LiDAR hits of every ``every``-th scan."""
    pts = []
    for k, t in enumerate(sorted(scans)):
        if k % every or t not in states:
            continue
        s = states[t]
        pts.append(scan_hits_world(s.x, s.y, s.psi, scans[t])[1])
    return np.vstack(pts) if pts else np.zeros((0, 2))


def figures(run_dir: Path) -> list[Path]:
    """Write the report figures of a run; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = load(run_dir)
    out = run_dir / "report"
    out.mkdir(exist_ok=True)
    paths = []
    vids = sorted(d["states"])
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    fig, ax = plt.subplots(figsize=(8, 8))
    if d["geometry"] is not None:
        for ob in d["geometry"].obstacles:
            if isinstance(ob, CircleObstacle):
                a = np.linspace(0, 2 * np.pi, 73)
                ax.plot(ob.center.y + ob.radius * np.sin(a), ob.center.x + ob.radius * np.cos(a), "k-", lw=0.6)
            else:
                v = np.vstack([ob.vertices, ob.vertices[:1]])
                ax.plot(v[:, 1], v[:, 0], "k-", lw=0.6)
    for i, vid in enumerate(vids):
        c = colours[i % len(colours)]
        pts = lidar_map(d["states"][vid], d["scans"][vid])
        if len(pts):
            ax.scatter(pts[:, 1], pts[:, 0], s=0.3, color="0.55", label="LiDAR map" if i == 0 else None)
        track = np.array([[s.x, s.y] for _, s in sorted(d["states"][vid].items())])
        ax.plot(track[:, 1], track[:, 0], color=c, lw=1.6, label=f"{vid} track")
        m = d["missions"].get(vid)
        if m is not None:
            if len(m.waypoints):
                ax.plot(m.waypoints[:, 1], m.waypoints[:, 0], "o", color=c, mfc="none", ms=8, label="waypoints")
            ax.plot(m.goal.y, m.goal.x, "*", color=c, ms=14, label="goal")
    ax.set(xlabel="east (m)", ylabel="north (m)", title="trajectory over the LiDAR map", aspect="equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    paths.append(_save(fig, out / "trajectory.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    for i, vid in enumerate(vids):
        c = colours[i % len(colours)]
        scans = d["scans"][vid]
        ts = sorted(scans)
        ax.plot(ts, [_min_range(scans[t]) for t in ts], color=c, lw=1.0, label=f"{vid}: minimum LiDAR range")
        cl = d["clearance"][vid]
        ax.plot([x.stamp for x in cl], [x.min_clearance for x in cl], color=c, lw=1.0, ls="--",
                label=f"{vid}: ground-truth hull clearance")
    ax.set(xlabel="time (s)", ylabel="distance (m)", title="minimum distance to obstacles")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "min_distance.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    for i, vid in enumerate(vids):
        c = colours[i % len(colours)]
        g = [x for x in d["guidance"][vid] if x.mode != "complete"]
        t = [x.stamp for x in g]
        ax.plot(t, np.degrees(np.unwrap([x.psi_d for x in g])), color=c, lw=1.0, ls="--", label=f"{vid}: desired")
        ax.plot(t, np.degrees(np.unwrap([x.psi for x in g])), color=c, lw=1.4, label=f"{vid}: actual")
    ax.set(xlabel="time (s)", ylabel="heading (deg)", title="desired and actual heading")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "heading.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    for vid in vids:
        states = [s for _, s in sorted(d["states"][vid].items())]
        t = [s.stamp for s in states]
        a = states[0].actuators if states else None
        if a is not None and a.kind == "rudder_shaft":
            ax.plot(t, [math.degrees(s.actuators.rudder_angle) for s in states], label=f"{vid}: rudder (deg)")
            ax.plot(t, [s.actuators.shaft_speed for s in states], label=f"{vid}: shaft (rad/s)")
        elif a is not None:
            ax.plot(t, [s.actuators.shaft_speed_port for s in states], label=f"{vid}: port shaft (rad/s)")
            ax.plot(t, [s.actuators.shaft_speed_starboard for s in states], label=f"{vid}: starboard shaft (rad/s)")
    ax.set(xlabel="time (s)", title="actuators")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "actuators.png"))
    return paths


def _min_range(scan: LidarScan) -> float:
    r = np.asarray(scan.ranges, dtype=float)
    r = r[np.isfinite(r)]
    return float(r.min()) if len(r) else math.nan


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", type=Path, metavar="RUN", help="a run folder (runs/<run-id>) with recording.mcap")


def run(args: argparse.Namespace) -> int:
    if not (args.run_dir / "recording.mcap").is_file():
        print(f"shipsim report: {args.run_dir}/recording.mcap not found", file=sys.stderr)
        return EXIT_USAGE
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("shipsim report: needs matplotlib: pip install 'shipsim[report]'", file=sys.stderr)
        return EXIT_USAGE
    for path in figures(args.run_dir):
        print(path)
    return ExitStatus.OK
