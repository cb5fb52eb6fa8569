"""Drive a vessel by hand: hold the rudder and shaft speed you give for a while, then stop.

    shipsim run scenario1 --mode realtime --without autonomy --router-port 7450 --run-id demo &
    python examples/drive_by_hand.py --run demo --vessel own --connect tcp/127.0.0.1:7450 \\
        --rudder 15 --rpm 538 --duration 20

Puts a ``shipsim.ActuatorCommand/1`` on ``shipsim/<run>/vessel/<vid>/cmd`` ten times a
second, stamped with the vessel's latest state. A rudder ship (ONRT, KVLCC2) takes
``rudder_shaft`` (rudder angle in rad, positive turns to starboard; shaft speed in rad/s); the
Otter takes ``twin_shaft`` (port and starboard shaft speeds, rad/s): ``--rpm`` on both, and
``--rudder`` as a difference between them. Without commands for 1 s the dynamics stops the
propellers by itself (its failsafe); this program ends by sending a stop.
"""

from __future__ import annotations

import math
import sys

from outside import Latest, arguments, encode, encoding, open_session, stop_on_signals

RPM = 2 * math.pi / 60  # rad/s per rpm


def actuators(kind: str, rudder_deg: float, rpm: float) -> dict:
    """The command's ``actuators`` map for a vessel whose state says ``kind``."""
    if kind == "rudder_shaft":
        return {"kind": "rudder_shaft", "rudder_angle": math.radians(rudder_deg), "shaft_speed": rpm * RPM}
    turn = rudder_deg / 35.0 * rpm / 2  # starboard turn: more thrust to port
    return {"kind": "twin_shaft", "shaft_speed_port": (rpm + turn) * RPM, "shaft_speed_starboard": (rpm - turn) * RPM}


def main(argv: list[str] | None = None) -> int:
    p = arguments(__doc__.splitlines()[0])
    p.add_argument("--rudder", type=float, default=0.0, help="rudder angle, deg, positive to starboard")
    p.add_argument("--rpm", type=float, default=538.0, help="shaft speed, rpm (default 538, the ONRT's)")
    p.add_argument("--duration", type=float, default=10.0, help="how long to hold them, wall seconds")
    args = p.parse_args(argv)
    stop = stop_on_signals()
    session = open_session(args.connect, stop)
    if session is None:
        return 0
    base = f"shipsim/{args.run}/vessel/{args.vessel}"
    states = Latest(session, f"{base}/state")
    pub = session.declare_publisher(f"{base}/cmd", encoding=encoding("shipsim.ActuatorCommand/1"))
    try:
        state = None
        while state is None and not stop.is_set():
            state = states.wait(0.5)  # the vessel's kind and clock come from its state
        seq = 0

        def put(rudder: float, rpm: float) -> None:
            nonlocal seq
            now = states.message or state
            pub.put(
                encode(
                    {
                        "schema": "shipsim.ActuatorCommand/1",
                        "stamp": now["stamp"],
                        "seq": seq,
                        "vessel_id": args.vessel,
                        "actuators": actuators(now["actuators"]["kind"], rudder, rpm),
                    }
                )
            )
            seq += 1

        print(
            f"driving {args.vessel}: rudder {args.rudder:g} deg, {args.rpm:g} rpm for {args.duration:g} s",
            file=sys.stderr,
            flush=True,
        )
        for _ in range(max(1, round(args.duration * 10))):
            if stop.is_set():
                break
            put(args.rudder, args.rpm)
            stop.wait(0.1)
        if state is not None:
            put(0.0, 0.0)  # propellers stopped, rudder amidships
    finally:
        states.undeclare()
        pub.undeclare()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
