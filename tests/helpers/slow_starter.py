"""Test helper process: a lockstep participant that never finishes starting.

Usage: slow_starter.py RUN NAME ENDPOINT
Joins the network (its health answers "starting") and never announces itself, like a
service stuck in its start-up; it stops on SIGTERM.
"""

import sys

from shipsim.common.bus import Bus
from shipsim.common.service import stop_event
from shipsim.common.zenoh_config import BusConfig

run, name, endpoint = sys.argv[1], sys.argv[2], sys.argv[3]
stop = stop_event()
with Bus(name, run, BusConfig(mode="peer", connect=[endpoint])):
    print("starting", flush=True)
    stop.wait(120)
