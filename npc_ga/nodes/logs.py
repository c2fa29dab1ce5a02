"""A node's log lines at the cost of one C call, throttled per call site.

rclpy's RcutilsLogger works out who called it before it looks at its throttle:
inspect.getframeinfo and os.path.realpath on each frame up from its own files,
about 350 us a call here, whether the line is written or throttled away. The
coordinator writes a line every generation, and a node under a flood of bad
messages warns of each one: a throttled warning must cost next to nothing, or
the flood buys CPU time with it.

NodeLog writes the same records (severity, logger name, message, and the
caller's function, file and line) through the rcutils function that rclpy's own
logger calls, so that ROS's console format, levels (`--log-level`) and rosout
treat them alike. Its throttle is its own: at most one line per call site each
`every` seconds, as rclpy's `throttle_duration_sec`.
"""

from __future__ import annotations

import sys
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import LoggingSeverity

# s between two warnings of one kind: a flood of bad messages must not make a node spend its time logging
WARN_EVERY = 5.0


class NodeLog:
    """Log lines of one rclpy logger (a node's get_logger()).

    Args:
        logger: the rclpy logger whose name and level the lines take.
    """

    def __init__(self, logger):
        self.name = logger.name
        self._last: dict = {}  # call site -> monotonic time of its last line

    def debug(self, message: str, every: float | None = None) -> bool:
        """Write `message` at DEBUG (at most once per `every` s from this call site); return whether written."""
        return self._write(LoggingSeverity.DEBUG, message, every)

    def info(self, message: str, every: float | None = None) -> bool:
        """Write `message` at INFO; see debug."""
        return self._write(LoggingSeverity.INFO, message, every)

    def warning(self, message: str, every: float | None = None) -> bool:
        """Write `message` at WARN; see debug."""
        return self._write(LoggingSeverity.WARN, message, every)

    def error(self, message: str, every: float | None = None) -> bool:
        """Write `message` at ERROR; see debug."""
        return self._write(LoggingSeverity.ERROR, message, every)

    def _write(self, severity: LoggingSeverity, message: str, every: float | None) -> bool:
        if not _rclpy.rclpy_logging_logger_is_enabled_for(self.name, severity):
            return False
        caller = sys._getframe(2)
        code = caller.f_code
        if every is not None:
            site = (code, caller.f_lasti)  # two calls on one line are two sites, as in rclpy
            now = time.monotonic()
            last = self._last.get(site)
            if last is not None and now - last < every:
                return False
            self._last[site] = now
        _rclpy.rclpy_logging_rcutils_log(severity, self.name, message, code.co_name, code.co_filename, caller.f_lineno)
        return True
