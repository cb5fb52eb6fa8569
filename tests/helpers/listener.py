"""Test helper process: print every valid VesselState on a key as a JSON line.

Usage: listener.py RUN VESSEL ENDPOINT COUNT  -- exits after COUNT messages (or 20 s).
"""

import json
import sys

from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import VesselState
from shipsim.common.zenoh_config import BusConfig

run, vid, endpoint, count = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
with Bus("listener", run, BusConfig(mode="peer", connect=[endpoint])) as bus:
    q = bus.subscribe_queue(keys.state(run, vid), VesselState)
    bus.announce()
    got = 0
    while got < count:
        item = q.get(timeout=20)
        if item is None:
            break
        key, msg = item
        print(json.dumps({"key": key, "seq": msg.seq, "x": msg.x, "port": msg.actuators.shaft_speed_port}), flush=True)
        got += 1
    print(json.dumps({"rejected": bus.counters.rejected, "received": bus.counters.received}), flush=True)
