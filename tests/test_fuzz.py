"""Malformed payloads on every key the services subscribe to, while the run goes on.

A stray client (a separate Zenoh session through the run's router) sends 10 000 malformed
payloads per key with congestion control BLOCK (nothing dropped) to the services that
``shipsim run`` started, while their valid traffic flows. Every service must stay up (same
pid), keep processing the valid stream, and count every rejection in its health.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import zenoh

from conftest import running_stack, wait_until
from helpers.malformed import GENERATORS, payloads
from shipsim.common import codec, keys
from shipsim.common.bus import Bus
from shipsim.common.messages import ActuatorCommand, Guidance, Health, LidarScan, TwinShaft, VesselState
from shipsim.common.zenoh_config import BusConfig

PER_KEY = 10_000
RUN = "fz"
TEMPLATES = {
    "state": VesselState(
        stamp=1.0,
        vessel_id="own",
        kind="onrt",
        x=0.0,
        y=0.0,
        psi=0.0,
        actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
    ),
    "cmd": ActuatorCommand(
        stamp=1.0, vessel_id="own", actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0)
    ),
    "scan": LidarScan(
        stamp=1.0,
        vessel_id="own",
        angle_first=np.pi,
        angle_increment=-np.pi / 180,
        range_min=0.2,
        range_max=40.0,
        ranges=np.full(360, 10.0, "<f4"),
    ),
}
#: Which services subscribe to which vessel keys (realtime).
SUBSCRIBERS = {"state": ("world", "lidar", "autonomy", "viewer"), "cmd": ("dynamics",), "scan": ("autonomy", "viewer")}
SERVICES = ("world", "dynamics", "lidar", "autonomy", "viewer")


def test_every_malformed_payload_is_rejected_by_the_decoder_itself():
    """The generators' self-check: nothing they make is a valid message for vessel own."""
    for seed, (topic, template) in enumerate(TEMPLATES.items()):
        for i, raw in enumerate(payloads(template, len(GENERATORS) * 40, seed=seed)):
            try:
                msg = codec.decode(raw, type(template))
            except codec.DecodeError:
                continue
            assert msg.vessel_id != "own", (topic, GENERATORS[i % len(GENERATORS)].__name__)


@pytest.mark.integration
def test_malformed_payloads_on_every_subscribed_key_are_counted_and_the_run_goes_on(tmp_path):
    totals = {}
    with running_stack(tmp_path, RUN, "scenario1", "--mode", "realtime", "--max-time", "90") as (p, router):
        with Bus("stray", RUN, BusConfig(connect=[router])) as bus:

            def health() -> dict[str, Health]:
                return {h.service: h for h in bus.query(keys.health_any(RUN), Health, timeout=1.0)}

            assert wait_until(lambda: set(SERVICES) <= set(health()), 90.0)
            pids = json.loads((tmp_path / RUN / "services.json").read_text())
            before = health()
            states, guidance = [], []
            own = lambda k, m: None if m.vessel_id == "own" else "another vessel"  # noqa: E731  (ours too)
            bus.subscribe(keys.state(RUN, "own"), VesselState, lambda k, m: states.append(m), check=own)
            bus.subscribe(keys.guidance(RUN, "own"), Guidance, lambda k, m: guidance.append(m), check=own)
            assert wait_until(lambda: len(guidance) > 5, 30.0)
            t0 = time.monotonic()
            n_states, n_guidance = len(states), len(guidance)
            for i, (topic, template) in enumerate(TEMPLATES.items()):
                pub = bus.session.declare_publisher(
                    keys._vessel(RUN, "own", topic),
                    encoding=zenoh.Encoding(codec.encoding_of(type(template))),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
                for raw in payloads(template, PER_KEY, seed=100 + i):
                    pub.put(raw)
                pub.undeclare()
                totals[topic] = PER_KEY
            expected = {svc: sum(PER_KEY for topic, subs in SUBSCRIBERS.items() if svc in subs) for svc in SERVICES}

            def counted() -> dict[str, int]:
                h = health()
                return {svc: h[svc].rejected - before[svc].rejected for svc in expected if svc in h}

            wait_until(lambda: counted() == expected, 60.0)
            got = counted()
            elapsed = time.monotonic() - t0
            during_states, during_guidance = len(states) - n_states, len(guidance) - n_guidance
            after = json.loads((tmp_path / RUN / "services.json").read_text())
            print(
                f"\nfuzz: sent {sum(totals.values())} malformed payloads ({PER_KEY} per key on "
                f"{', '.join(totals)}); rejected {got}; crashes 0 expected, restarts "
                f"{sum(after[s]['pid'] != pids[s]['pid'] for s in expected)}; {elapsed:.1f} s; meanwhile "
                f"{during_states} states and {during_guidance} guidance messages"
            )
            assert got == expected  # every rejection counted, per service
            assert all(after[s]["pid"] == pids[s]["pid"] for s in expected), "a service crashed and was restarted"
            assert p.poll() is None, "the run went on"
            assert during_states > 5 * elapsed and during_guidance > 5 * elapsed  # the valid stream kept flowing
            assert states[-1].x > states[n_states].x  # and still steers the vessel along


@pytest.mark.integration
def test_malformed_ticks_and_step_reports_in_lockstep_are_counted_and_the_clock_goes_on(tmp_path):
    from shipsim.common.messages import StepDone, Tick

    run = "fzl"
    participants = ("world", "dynamics", "lidar", "autonomy")
    far = tmp_path / "far.toml"  # a goal the vessel does not reach while the fuzz goes on
    far.write_text(
        'name = "far"\ntime_limit = 36000.0\n[[obstacles]]\nkind = "circle"\nid = "buoy"\n'
        'center = [3000, 3000]\nradius = 1\n[[vessels]]\nid = "own"\nkind = "otter"\nstart = [0, 0]\n'
        "heading_deg = 0\n[vessels.mission]\ngoal = [5000, 0]\n"
    )
    with running_stack(tmp_path, run, str(far), "--no-rrd", "--no-report") as (p, router):
        with Bus("stray", run, BusConfig(connect=[router])) as bus:

            def health() -> dict[str, Health]:
                return {h.service: h for h in bus.query(keys.health_any(run), Health, timeout=1.0)}

            assert wait_until(lambda: {"clock", *participants} <= set(health()), 90.0)
            ticks = []
            bus.subscribe(keys.tick(run), Tick, lambda k, m: ticks.append(m))
            assert wait_until(lambda: len(ticks) > 10, 30.0)
            before = health()
            sent = {}
            for key, template in (
                (keys.tick(run), Tick(stamp=1.0, step=10, t=1.0, dt=0.1)),
                (keys.done(run, "world"), StepDone(stamp=1.0, service="world", step=10)),
            ):
                pub = bus.session.declare_publisher(
                    key,
                    encoding=zenoh.Encoding(codec.encoding_of(type(template))),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
                for raw in payloads(template, PER_KEY, seed=7):
                    pub.put(raw)
                pub.undeclare()
                sent[key] = PER_KEY
            expected = {svc: PER_KEY for svc in ("clock", *participants)}

            def counted() -> dict[str, int]:
                h = health()
                return {svc: h[svc].rejected - before[svc].rejected for svc in expected if svc in h}

            n_ticks = len(ticks)
            wait_until(lambda: counted() == expected, 60.0)
            got = counted()
            assert wait_until(lambda: len(ticks) > n_ticks + 20, 30.0), "the clock went on ticking"
            print(f"\nfuzz lockstep: sent {sum(sent.values())} malformed ticks and step reports; rejected {got}")
            assert got == expected
            assert p.poll() is None
