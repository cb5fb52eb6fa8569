"""Inline subscriptions (``ComponentIO.subscribe(..., inline=True)``, the viewer's): what comes
from the network is decoded on the host's thread, validated and counted as by the default
subscription, and no Python thread is started per subscription."""

from __future__ import annotations

import os
import threading

import pytest
import zenoh

from conftest import wait_until
from shipsim.common import codec, keys
from shipsim.common.component import Component, vessel_of_the_key
from shipsim.common.host import Host
from shipsim.common.messages import ActuatorCommand, TwinShaft

pytestmark = pytest.mark.integration


def cmd(vid="v1", seq=0):
    return ActuatorCommand(
        stamp=0.0, seq=seq, vessel_id=vid, actuators=TwinShaft(shaft_speed_port=float(seq), shaft_speed_starboard=2.0)
    )


class Sink(Component):
    name = "sink"

    def __init__(self, inline: bool, topics: int = 1) -> None:
        self.inline, self.topics = inline, topics
        self.got: list[tuple[str, int, int]] = []

    def start(self, io) -> None:
        self.io = io
        for i in range(self.topics):
            io.subscribe(
                keys.cmd(io.run, f"v{i + 1}"), ActuatorCommand, self._on, check=vessel_of_the_key, inline=self.inline
            )

    def _on(self, key, msg) -> None:
        self.got.append((key, msg.seq, threading.get_ident()))


def _threads() -> int:
    return len(os.listdir("/proc/self/task"))


def test_inline_messages_are_decoded_on_the_hosts_thread_in_order_and_bad_ones_counted(peer_config):
    bad = [b"", b"\xc1", codec.encode(cmd())[:-3], codec.encode(cmd(vid="v2"))]  # the last: another vessel's id
    with Host("r1", peer_config()) as a, Host("r1", peer_config(), strict=False) as b:
        sink = Sink(inline=True)
        io = b.add(sink)
        serving = threading.Thread(target=b.serve, kwargs={"poll": 0.05}, daemon=True)
        serving.start()
        out = a.add(Sink(inline=False, topics=0), name="source")
        pub = out.publisher(keys.cmd("r1", "v1"), ActuatorCommand)
        raw = a.session.declare_publisher(keys.cmd("r1", "v1"), congestion_control=zenoh.CongestionControl.BLOCK)
        assert wait_until(lambda: (pub.put(cmd(seq=10_000)), bool(sink.got))[1], 5.0)  # discovery done
        assert wait_until(lambda: (len(sink.got), io.counters.received) == (len(sink.got),) * 2, 2.0)
        first, rejected0 = len(sink.got), io.counters.rejected
        rounds = 30
        for i in range(rounds):
            for p in bad:
                raw.put(p)
            pub.put(cmd(seq=i))
        assert wait_until(lambda: len(sink.got) - first >= rounds, 10.0)
        assert wait_until(lambda: io.counters.rejected - rejected0 == rounds * len(bad), 5.0)
        b.finish()
        serving.join(5.0)
        got = sink.got[first:]
        assert [seq for _, seq, _ in got] == list(range(rounds))  # every valid one, in order
        assert {key for key, _, _ in got} == {"shipsim/r1/vessel/v1/cmd"}
        assert {tid for _, _, tid in got} == {serving.ident}  # handled on the host's thread
        assert io.counters.received == first + rounds
        assert io.counters.last_error.endswith("message of vessel 'v2' on the key of 'v1'")
        raw.undeclare()


def test_inline_subscriptions_start_no_python_thread_each(peer_config):
    with Host("r1", peer_config()) as h:
        h.add(Sink(inline=True, topics=1), name="warm")  # Zenoh's own threads are up
        before = _threads()
        h.add(Sink(inline=True, topics=6), name="inline")
        inline = _threads() - before
        before = _threads()
        h.add(Sink(inline=False, topics=6), name="threaded")
        threaded = _threads() - before
    # each component also declares its health queryable (a Python callback: one thread of its own)
    assert threaded - inline == 6, (inline, threaded)
