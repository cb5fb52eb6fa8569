"""Logging at a bounded rate, so a flood of bad payloads cannot flood the log.

May touch: logging, time.
"""

from __future__ import annotations

import logging
import threading
import time


class RateLimitedLog:
    """Log at most one message per ``interval`` seconds; say how many were suppressed.

    Parameters
    ----------
    logger : logging.Logger
        Where messages go.
    interval : float
        Minimum wall-clock time between two emitted messages, s.
    level : int
        Logging level of the emitted messages.
    clock : callable
        Monotonic time source, s (injectable for tests).
    """

    def __init__(
        self, logger: logging.Logger, interval: float = 5.0, level: int = logging.WARNING, clock=time.monotonic
    ) -> None:
        self.logger = logger
        self.interval = interval
        self.level = level
        self._clock = clock
        self._last = -float("inf")
        self._suppressed = 0
        self._lock = threading.Lock()

    def __call__(self, message: str) -> bool:
        """Log ``message`` unless one was logged less than ``interval`` ago; True if logged."""
        with self._lock:
            now = self._clock()
            if now - self._last < self.interval:
                self._suppressed += 1
                return False
            suppressed, self._suppressed, self._last = self._suppressed, 0, now
        if suppressed:
            message = f"{message} ({suppressed} similar messages suppressed)"
        self.logger.log(self.level, message)
        return True
