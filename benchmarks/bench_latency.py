"""One-way latency of shipsim messages between two processes through the router.

``python -m benchmarks.bench_latency [--quick]``

A router process, a receiver process (a :class:`~shipsim.common.bus.Bus` subscriber that
decodes and validates, as every service does) and this process publishing, all on loopback,
all clients of the router (the routed path: one hop more than peer-to-peer). Each message is
sent alone (the next one after the previous one arrived or 20 ms passed), its send time taken
just before ``put``; the receiver notes the arrival time after decoding. Both clocks are the
system-wide ``CLOCK_MONOTONIC``. Reported per message type: p50 and p99, µs. Baseline: the
same path with raw bytes and no decode (what Zenoh itself costs from Python). Also: the
receiving process's CPU time per message (every delivery costs it, whatever it carries).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import emit, machine, router

RECEIVER = r"""
import json, sys, threading, time
from shipsim.common.bus import Bus
from shipsim.common.zenoh_config import BusConfig
from shipsim.common import keys
endpoint, out, n_total = sys.argv[1], sys.argv[2], int(sys.argv[3])
arrivals, done, cpu = [], threading.Event(), []
def got(key, payload):
    arrivals.append((key.rsplit('/', 1)[-1], time.monotonic_ns()))
    if len(arrivals) == 1:
        cpu.append(time.process_time())
    if len(arrivals) >= n_total:
        cpu.append(time.process_time())
        done.set()
with Bus("receiver", "lat", BusConfig(connect=[endpoint])) as bus:
    for topic in ("state", "scan", "cmd"):
        bus.subscribe(keys.any_vessel("lat", topic), None, lambda k, m: got(k, m))
    bus.subscribe_raw("shipsim/lat/raw/*", lambda k, data, enc: got(k, data))
    bus.announce()
    done.wait(600)
json.dump({"arrivals": arrivals, "cpu_per_message_s": (cpu[-1] - cpu[0]) / max(1, len(arrivals) - 1)},
          open(out, "w"))
"""


def _messages():
    from shipsim.common.messages import ActuatorCommand, LidarScan, TwinShaft, VesselState

    ranges = np.linspace(0.5, 40.0, 720).astype("<f4")
    ranges[::7] = np.inf
    return {
        "state": VesselState(
            stamp=1.0,
            vessel_id="v",
            kind="otter",
            x=1.0,
            y=2.0,
            psi=0.3,
            actuators=TwinShaft(shaft_speed_port=50.0, shaft_speed_starboard=48.0),
        ),
        "scan": LidarScan(
            stamp=1.0,
            vessel_id="v",
            angle_first=np.pi,
            angle_increment=-np.pi / 360,
            range_min=0.2,
            range_max=40.0,
            ranges=ranges,
        ),
        "cmd": ActuatorCommand(
            stamp=1.0, vessel_id="v", actuators=TwinShaft(shaft_speed_port=50.0, shaft_speed_starboard=48.0)
        ),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_latency", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="500 messages per type instead of 3000")
    args = ap.parse_args(argv)
    n = 500 if args.quick else 3000
    from shipsim.common import codec, keys
    from shipsim.common.bus import Bus
    from shipsim.common.zenoh_config import BusConfig

    msgs = _messages()
    with tempfile.TemporaryDirectory() as tmp, router("lat") as endpoint:
        out = Path(tmp) / "arrivals.json"
        receiver = None
        try:
            receiver = subprocess.Popen(
                [sys.executable, "-c", RECEIVER, endpoint, str(out), str(n * 6)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
            sent: dict[str, list[int]] = {}
            with Bus("sender", "lat", BusConfig(connect=[endpoint])) as bus:
                from shipsim.common.messages import Health

                deadline = time.monotonic() + 30
                while not bus.query(keys.health("lat", "receiver"), Health, timeout=0.5):
                    assert time.monotonic() < deadline, "receiver did not start"
                time.sleep(0.5)
                pubs = {name: bus.publisher(keys._vessel("lat", "v", name), type(m)) for name, m in msgs.items()}
                raw = {name: bus.session.declare_publisher(f"shipsim/lat/raw/raw_{name}") for name in msgs}
                payloads = {name: codec.encode(m) for name, m in msgs.items()}
                for name, msg in msgs.items():
                    for kind in ("typed", "raw"):
                        label = name if kind == "typed" else f"raw_{name}"
                        times = sent.setdefault(label, [])
                        for _ in range(n):
                            t = time.monotonic_ns()
                            if kind == "typed":
                                pubs[name].put(msg)
                            else:
                                raw[name].put(payloads[name])
                            times.append(t)
                            time.sleep(0.002)  # one at a time: latency, not throughput
            receiver.wait(timeout=120)
            result = json.loads(out.read_text())
            arrivals = result["arrivals"]
        finally:
            if receiver is not None and receiver.poll() is None:
                receiver.terminate()
                receiver.wait(timeout=10)
    got: dict[str, list[int]] = {}
    for label, t in arrivals:
        got.setdefault(label, []).append(t)
    params = {"messages": n, "path": "client -> router -> client, loopback", **machine()}
    for name in msgs:
        lat = (np.array(got.get(name, [])) - np.array(sent[name][: len(got.get(name, []))])) / 1e3
        raw = got.get(f"raw_{name}", [])
        base = (np.array(raw) - np.array(sent[f"raw_{name}"][: len(raw)])) / 1e3
        for q in (50, 99):
            emit(
                "latency",
                f"{name}_p{q}",
                float(np.percentile(lat, q)),
                "us",
                baseline=float(np.percentile(base, q)),
                params=params | {"received": int(lat.size), "baseline_is": "raw bytes, no decode"},
            )
    emit(
        "latency",
        "receive_cpu_per_message_us",
        result["cpu_per_message_s"] * 1e6,
        "us",
        params=params
        | {
            "what": "CPU time of the receiving process (all its threads) per message, one message "
            "every ~2 ms: what each delivery costs the machine, whatever the payload"
        },
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
