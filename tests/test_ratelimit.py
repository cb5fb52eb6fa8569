"""Rejections are logged at a bounded rate, and the suppressed count is reported."""

import logging

from shipsim.common.ratelimit import RateLimitedLog


def test_at_most_one_line_per_interval_with_the_suppressed_count(caplog):
    now = [0.0]
    log = RateLimitedLog(logging.getLogger("t"), interval=5.0, clock=lambda: now[0])
    with caplog.at_level(logging.WARNING):
        emitted = [log(f"bad {i}") for i in range(1000)]
        now[0] = 5.0
        log("later")
    assert sum(emitted) == 1
    assert [r.getMessage() for r in caplog.records] == ["bad 0", "later (999 similar messages suppressed)"]
