"""Throttled log lines that cost nothing when they are not due.

rclpy's ``throttle_duration_sec`` identifies the call site by inspecting the caller's frame:
about 1 ms per call here, even when nothing is printed. On a path that a flood of rejected
samples runs a thousand times a second that was the whole budget of the node, and the
genuine samples were dropped from the queue behind the junk. This keeps one monotonic
timestamp per key and calls the logger only when a line is due.
"""

from __future__ import annotations

import math
import time


class ThrottledLogger:
    """``info``/``warn``/``error`` at most once per ``period`` seconds (steady clock) per key.

    Parameters
    ----------
    logger : an rclpy logger (``node.get_logger()``).
    """

    def __init__(self, logger) -> None:
        self._logger = logger
        self._last: dict[str, float] = {}

    def info(self, text: str, period: float, key: str | None = None) -> None:
        """As :meth:`warn`, at info level."""
        if self._due(text if key is None else key, period):
            self._logger.info(text)

    def warn(self, text: str, period: float, key: str | None = None) -> None:
        """Log ``text`` as a warning unless a line of ``key`` (default: the text) was
        logged less than ``period`` seconds ago."""
        if self._due(text if key is None else key, period):
            self._logger.warn(text)

    def error(self, text: str, period: float, key: str | None = None) -> None:
        """As :meth:`warn`, at error level."""
        if self._due(text if key is None else key, period):
            self._logger.error(text)

    def _due(self, key: str, period: float) -> bool:
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) < period:
            return False
        self._last[key] = now
        return True
