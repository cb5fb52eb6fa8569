"""An outside planner in a few lines: steer for the goal along the free bearing nearest to it.

    shipsim run scenario1 --mode realtime --without autonomy --router-port 7450 --run-id demo &
    python examples/outside_planner.py --run demo --vessel own --connect tcp/127.0.0.1:7450

Takes the vessel's mission (``shipsim/<run>/mission/<vid>``, asked of the world), its state
and its scans (``vessel/<vid>/state``, ``vessel/<vid>/scan``) and puts rudder commands on
``vessel/<vid>/cmd``: of the LiDAR bearings with nothing nearer than ``--clear`` metres (each
obstacle ray also blocks the bearings a hull-width around it), the one nearest the goal's
bearing; then the rudder steers the heading error down. It stops at the goal. For a rudder
ship (the ONRT of scenario1); a sketch, not the paper's planner (that is
``services/autonomy/planners/paper.py``).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from outside import Latest, arguments, array, encode, encoding, fetch, open_session, stop_on_signals


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def desired_heading(state: dict, scan: dict, goal: tuple[float, float], clear: float, half_beam: float) -> float:
    """The heading to steer, rad: the free bearing nearest the goal's."""
    ranges = array(scan["ranges"])
    bearings = scan["angle_first"] + np.arange(len(ranges)) * scan["angle_increment"]
    to_goal = math.atan2(goal[1] - state["y"], goal[0] - state["x"])
    blocked = ranges < clear  # -inf (too near) too; +inf (nothing) is free
    for b, r in zip(bearings[blocked], np.maximum(ranges[blocked], 0.5)):  # widen by the hull
        blocked |= np.abs(wrap(bearings - b)) < math.atan2(half_beam, r)
    if blocked.all():
        return state["psi"] + math.pi / 2  # boxed in: turn away
    error = np.abs(wrap(state["psi"] + bearings - to_goal))
    return state["psi"] + bearings[np.argmin(np.where(blocked, np.inf, error))]


def main(argv: list[str] | None = None) -> int:
    p = arguments(__doc__.splitlines()[0])
    p.add_argument("--clear", type=float, default=11.0, help="free bearing: nothing nearer, m (default 11)")
    p.add_argument("--rpm", type=float, default=538.0, help="shaft speed, rpm (default 538)")
    args = p.parse_args(argv)
    stop = stop_on_signals()
    session = open_session(args.connect, stop)
    if session is None:
        return 0
    base = f"shipsim/{args.run}"
    mission = fetch(session, f"{base}/mission/{args.vessel}", "shipsim.Mission/1", stop)
    vessel = f"{base}/vessel/{args.vessel}"
    states, scans = Latest(session, f"{vessel}/state"), Latest(session, f"{vessel}/scan")
    pub = session.declare_publisher(f"{vessel}/cmd", encoding=encoding("shipsim.ActuatorCommand/1"))
    try:
        if mission is None:
            return 0
        goal, seq = (mission["goal"]["x"], mission["goal"]["y"]), 0
        print(f"outside_planner: goal {goal}", file=sys.stderr, flush=True)
        while not stop.is_set():
            scan = scans.wait(0.5)
            state = states.message
            if scan is None or state is None:
                continue
            arrived = math.hypot(goal[0] - state["x"], goal[1] - state["y"]) < mission["acceptance_radius"]
            psi_d = desired_heading(state, scan, goal, args.clear, half_beam=1.5)
            rudder = float(np.clip(1.5 * wrap(psi_d - state["psi"]), -0.6, 0.6))  # rad, 35 deg at most
            pub.put(
                encode(
                    {
                        "schema": "shipsim.ActuatorCommand/1",
                        "stamp": state["stamp"],
                        "seq": seq,
                        "vessel_id": args.vessel,
                        "actuators": {
                            "kind": "rudder_shaft",
                            "rudder_angle": 0.0 if arrived else rudder,
                            "shaft_speed": 0.0 if arrived else args.rpm * 2 * math.pi / 60,
                        },
                    }
                )
            )
            seq += 1
            if arrived:
                print("outside_planner: at the goal", file=sys.stderr, flush=True)
                break
    finally:
        states.undeclare()
        scans.undeclare()
        pub.undeclare()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
