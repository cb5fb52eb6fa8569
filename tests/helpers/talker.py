"""Test helper process: publish VesselState messages on a key until told to stop.

Usage: talker.py RUN VESSEL ENDPOINT COUNT
Waits for a subscriber (the listener's liveliness token), publishes COUNT states, then
waits for SIGTERM.
"""

import sys
import time

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import TwinShaft, VesselState
from shipsim.common.service import stop_event
from shipsim.common.zenoh_config import BusConfig

run, vid, endpoint, count = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
stop = stop_event()
with Bus("talker", run, BusConfig(mode="peer", connect=[endpoint])) as bus:
    ready = []
    bus.watch_liveliness(keys.alive(run, "listener"), lambda k, alive: ready.append(alive))
    deadline = time.monotonic() + 20
    while not ready and time.monotonic() < deadline:
        time.sleep(0.01)
    pub = bus.publisher(keys.state(run, vid), VesselState)
    for i in range(count):
        pub.put(
            VesselState(
                stamp=0.1 * i,
                seq=pub.next_seq(),
                vessel_id=vid,
                kind="otter",
                x=float(i),
                y=-float(i),
                psi=0.01 * i,
                actuators=TwinShaft(shaft_speed_port=1.0 * i, shaft_speed_starboard=2.0),
            )
        )
    print("sent", count, flush=True)
    stop.wait(30)
