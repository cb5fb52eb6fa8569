"""The component runtime without a network: the lockstep driver, the host's delivery order,
timers with catch-up, and the isolation of what components receive."""

from __future__ import annotations

import pytest

from shipsim.common import keys
from shipsim.common.component import Component, LockstepDriver, Rate
from shipsim.common.host import Host, key_matches
from shipsim.common.messages import StepDone, Tick, TwinShaft, VesselState


class _Stepper(Component):
    """Runs a step whenever a state stamped t_k is in; records what it did and reports."""

    def __init__(self, name: str, gated: bool = False) -> None:
        self.name, self.gated = name, gated
        self.stamps: set[float] = set()
        self.steps: list[int] = []

    def start(self, io) -> None:
        self.io = io
        io.subscribe(keys.state(io.run, "own"), VesselState, self._on_state)
        self.driver = LockstepDriver(
            io, lambda t, k: t in self.stamps, lambda t, k: self.steps.append(k), gated=self.gated
        )

    def _on_state(self, key, msg) -> None:
        if self.driver.admit(key, msg):
            self.stamps.add(msg.stamp)
        self.driver.poll()


class _Clockish(Component):
    name = "clockish"

    def start(self, io) -> None:
        self.io = io
        self.done: list[StepDone] = []
        self.tick = io.publisher(keys.tick(io.run), Tick)
        self.state = io.publisher(keys.state(io.run, "own"), VesselState)
        io.subscribe(keys.done_any(io.run), StepDone, lambda k, m: self.done.append(m))

    def send_tick(self, step, through=None, final=False):
        self.tick.put(
            Tick(
                stamp=step * 0.1,
                seq=self.tick.next_seq(),
                step=step,
                t=step * 0.1,
                dt=0.1,
                through=through,
                final=final,
            )
        )

    def send_state(self, k, stamp=None):
        self.state.put(
            VesselState(
                stamp=k * 0.1 if stamp is None else stamp,
                seq=self.state.next_seq(),
                vessel_id="own",
                kind="otter",
                x=0.0,
                y=0.0,
                psi=0.0,
                actuators=TwinShaft(shaft_speed_port=0.0, shaft_speed_starboard=0.0),
            )
        )


def _drain(host: Host) -> None:
    while host._local:
        host._call(host._local.popleft())


@pytest.fixture
def rig():
    host = Host("unit")
    clock = _Clockish()
    host.add(clock)
    yield host, clock
    host.close()


def test_a_window_runs_each_step_as_its_input_comes_and_reports_once(rig):
    host, clock = rig
    part = _Stepper("p")
    host.add(part)
    clock.send_tick(0, through=4)
    for k in range(5):
        clock.send_state(k)
    _drain(host)
    assert part.steps == [0, 1, 2, 3, 4]
    assert [(d.service, d.step) for d in clock.done] == [("p", 4)]  # one StepDone, for the last step


def test_inputs_may_come_before_their_tick_and_a_repeated_tick_is_answered_again(rig):
    host, clock = rig
    part = _Stepper("p")
    host.add(part)
    clock.send_state(0)
    clock.send_state(1)
    _drain(host)
    assert part.steps == []  # no tick yet: no dt, no step
    clock.send_tick(0)
    _drain(host)
    assert part.steps == [0, 1]  # step 1 worked ahead: its input is in
    clock.send_tick(0)  # re-sent
    clock.send_tick(1)
    _drain(host)
    assert [d.step for d in clock.done] == [0, 0, 1] and part.steps == [0, 1]


def test_a_gated_component_runs_only_granted_steps_and_a_final_tick_cuts_the_window(rig):
    host, clock = rig
    gated = _Stepper("g", gated=True)
    host.add(gated)
    for k in range(6):
        clock.send_state(k)
    clock.send_tick(0, through=2)
    _drain(host)
    assert gated.steps == [0, 1, 2]  # inputs for 3..5 are in, but not granted
    clock.send_tick(3, through=9)
    clock.send_tick(5, final=True)  # the run ends at step 5 (the world's verdict)
    _drain(host)
    assert gated.steps == [0, 1, 2, 3, 4, 5] and [d.step for d in clock.done][-1] == 5
    clock.send_state(6)
    clock.send_state(7)
    _drain(host)
    assert gated.steps[-1] == 5  # nothing past the final step


def test_inputs_that_are_no_step_time_or_past_the_grant_are_rejected_and_counted(rig):
    host, clock = rig
    gated = _Stepper("g", gated=True)
    io = host.add(gated)
    clock.send_tick(0, through=1)
    _drain(host)
    before = io.counters.rejected
    clock.send_state(0, stamp=0.15)  # between steps
    clock.send_state(5)  # step 5: beyond the grant (through 1) + 1
    clock.send_state(2)  # step 2: state_{k+1} of the last granted step, fine
    _drain(host)
    assert io.counters.rejected - before == 2
    assert 0.2 in gated.stamps and 0.5 not in gated.stamps


def test_the_host_delivers_in_publication_order_on_one_thread(rig):
    host, clock = rig
    seen = []

    class Listener(Component):
        name = "listener"

        def start(self, io):
            io.subscribe(keys.any_vessel(io.run, "state"), VesselState, lambda k, m: seen.append(m.stamp))

    host.add(Listener())
    for k in (3, 1, 2):
        clock.send_state(k)
    _drain(host)
    assert seen == [3 * 0.1, 1 * 0.1, 2 * 0.1]


def test_a_timer_late_by_several_periods_runs_once_and_keeps_its_phase():
    r = Rate(0.1, start=10.0)
    assert not r.due(9.99)
    assert r.due(10.0) and r.next == pytest.approx(10.1)
    assert r.due(10.55) and r.next == pytest.approx(10.6)  # late by four periods: once
    assert not r.due(10.59)


@pytest.mark.parametrize(
    "pattern, key, matches",
    [
        ("shipsim/r/**", "shipsim/r/vessel/a/state", True),
        ("shipsim/r/vessel/*/state", "shipsim/r/vessel/a/state", True),
        ("shipsim/r/vessel/*/state", "shipsim/r/vessel/a/scan", False),
        ("shipsim/r/svc/*/health", "shipsim/r/svc/a/b/health", False),
        ("shipsim/r/**/health", "shipsim/r/svc/a/health", True),
        ("shipsim/r/mission/*", "shipsim/s/mission/a", False),
    ],
)
def test_key_expressions_match_as_zenoh_matches_them(pattern, key, matches):
    assert key_matches(pattern, key) == matches
