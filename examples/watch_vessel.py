"""Watch a vessel: print its state once per simulated second (position, heading, speed).

    shipsim run scenario1 --mode realtime --router-port 7450 --run-id demo &
    python examples/watch_vessel.py --run demo --vessel own --connect tcp/127.0.0.1:7450

Subscribes to ``shipsim/<run>/vessel/<vid>/state`` (``shipsim.VesselState/1``: x north and
y east in m, psi the heading in rad from north, clockwise, u the surge speed in m/s).
"""

from __future__ import annotations

import math
import sys

from outside import Latest, arguments, open_session, stop_on_signals


def main(argv: list[str] | None = None) -> int:
    p = arguments(__doc__.splitlines()[0])
    p.add_argument("--every", type=float, default=1.0, help="simulated seconds between lines (default 1)")
    p.add_argument("--count", type=int, default=0, help="stop after this many lines (default: never)")
    args = p.parse_args(argv)
    stop = stop_on_signals()
    session = open_session(args.connect, stop)
    if session is None:
        return 0
    states = Latest(session, f"shipsim/{args.run}/vessel/{args.vessel}/state")
    shown, last = 0, -math.inf
    try:
        while not stop.is_set() and (args.count == 0 or shown < args.count):
            s = states.wait(0.5)
            if s is None or s["stamp"] < last + args.every:
                continue
            last = s["stamp"]
            print(
                f"t {s['stamp']:7.1f} s  x {s['x']:7.2f} m  y {s['y']:7.2f} m  "
                f"heading {math.degrees(s['psi']) % 360:6.1f} deg  speed {s['u']:5.2f} m/s",
                flush=True,
            )
            shown += 1
    finally:
        states.undeclare()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
