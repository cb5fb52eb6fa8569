"""zenoh's own late-joiner cache (``zenoh.ext`` AdvancedPublisher / AdvancedSubscriber) against
our plain queryables (``serve`` / ``serve_latest`` / ``query_until``): the facts behind docs/howto/other-language.md
"Late joiners: zenoh.ext evaluated", checked on the installed zenoh so that a release that
changes them shows here."""

from __future__ import annotations

import pytest
import zenoh
import zenoh.ext as zx

from conftest import wait_until
from shipsim.common import keys
from shipsim.common.bus import Bus
from shipsim.common.messages import WorldGeometry
from shipsim.common.zenoh_config import BusConfig

pytestmark = pytest.mark.integration
KEY = keys.geometry("r1")


def _session(router: str, timestamping: bool):
    config = BusConfig(mode="peer", connect=[router]).build()
    if timestamping:
        config.insert_json5("timestamping/enabled", "true")
    return zenoh.open(config)


def test_the_advanced_publisher_needs_timestamping_which_our_sessions_do_not_enable(router):
    s = _session(router, timestamping=False)
    try:
        with pytest.raises(zenoh.ZError, match="timestamping"):
            zx.declare_advanced_publisher(s, KEY, cache=zx.CacheConfig(max_samples=1), publisher_detection=True)
    finally:
        s.close()


def test_its_cache_reaches_advanced_subscribers_but_not_a_plain_query(router):
    pub_s, sub_s, plain_s = (_session(router, timestamping=True) for _ in range(3))
    try:
        pub = zx.declare_advanced_publisher(pub_s, KEY, cache=zx.CacheConfig(max_samples=1), publisher_detection=True)
        pub.put(b"geometry")
        got = []
        sub = zx.declare_advanced_subscriber(
            sub_s,
            KEY,
            lambda s: got.append(s.payload.to_bytes()),
            history=zx.HistoryConfig(detect_late_publishers=True, max_samples=1),
        )
        assert wait_until(lambda: got, 5.0) and got == [b"geometry"]  # the late joiner has the history
        # What a client with plain zenoh (any language, no zenoh-ext) does: it gets nothing.
        assert [r for r in plain_s.get(KEY, timeout=1.0) if r.ok is not None] == []
        assert [r for r in plain_s.get(KEY + "/**", timeout=1.0) if r.ok is not None] == []
        # The cache lives under verbatim '@adv' chunks, which 'shipsim/**' (our ACL rules) does not match.
        tokens = [
            str(r.ok.key_expr) for r in plain_s.liveliness().get(KEY + "/@adv/**", timeout=1.0) if r.ok is not None
        ]
        assert tokens and all(t.startswith(KEY + "/@adv/pub/") for t in tokens)
        assert not [r for r in plain_s.liveliness().get("shipsim/**", timeout=1.0) if r.ok is not None]
        sub.undeclare()
        pub.undeclare()
    finally:
        for s in (pub_s, sub_s, plain_s):
            s.close()


def test_our_served_message_answers_a_plain_query(router):
    geometry = WorldGeometry(stamp=0.0, obstacles=[], x_min=-1.0, x_max=1.0, y_min=-1.0, y_max=1.0)
    with Bus("world", "r1", BusConfig(mode="peer", connect=[router])) as world:
        world.serve(KEY, geometry)
        plain = _session(router, timestamping=False)
        try:

            def answered():
                return [r.ok.payload.to_bytes() for r in plain.get(KEY, timeout=1.0) if r.ok is not None]

            assert wait_until(answered, 5.0)
        finally:
            plain.close()
