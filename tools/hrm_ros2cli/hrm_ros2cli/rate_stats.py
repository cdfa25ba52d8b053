"""Publishing-rate statistics of `ros2 topic hz`, as ros2cli computes and prints them.

Pure: times are integer nanoseconds from whichever clock the caller uses (ROS or wall time).
"""

import math
from typing import NamedTuple

DEFAULT_WINDOW_SIZE = 10000
_PRINT_PERIOD_NS = 1_000_000_000


class RateStats(NamedTuple):
    """One report: average rate [Hz], min/max/std-dev interval [s], intervals in the window."""

    rate_hz: float
    min_s: float
    max_s: float
    std_dev_s: float
    window: int

    def format(self) -> str:
        """The two lines ros2cli prints for one report."""
        return (
            f'average rate: {self.rate_hz:.3f}\n\tmin: {self.min_s:.3f}s '
            f'max: {self.max_s:.3f}s std dev: {self.std_dev_s:.5f}s window: {self.window}'
        )


class RateMonitor:
    """Arrival intervals over a sliding window; a report at most once a second of message time."""

    def __init__(self, window_size: int = DEFAULT_WINDOW_SIZE) -> None:
        if window_size < 1:
            raise ValueError(f'window_size must be >= 1, got {window_size}')
        self.window_size = window_size
        self._intervals_ns: list[int] = []
        self._first_ns = -1
        self._last_ns = 0
        self._last_report_ns = 0
        self.time_reset = False

    def add(self, now_ns: int) -> None:
        """Record one arrival at `now_ns`; a clock of 0 or one going backwards restarts."""
        self.time_reset = False
        if now_ns == 0:
            if self._intervals_ns:
                self.time_reset = True
                self._intervals_ns = []
            return
        if self._first_ns < 0 or self._first_ns > now_ns:
            self._first_ns = now_ns
            self._last_ns = now_ns
            self._intervals_ns = []
        else:
            self._intervals_ns.append(now_ns - self._last_ns)
            self._last_ns = now_ns
        if len(self._intervals_ns) > self.window_size:
            self._intervals_ns.pop(0)

    def report(self) -> RateStats | None:
        """Statistics when a second of arrivals has passed since the last report, else None."""
        if not self._intervals_ns:
            return None
        if self._last_report_ns == 0:
            self._last_report_ns = self._last_ns
            return None
        if self._last_ns < self._last_report_ns + _PRINT_PERIOD_NS:
            return None
        self._last_report_ns = self._last_ns
        return interval_stats(self._intervals_ns)


def interval_stats(intervals_ns: list[int]) -> RateStats:
    """Rate and spread of a non-empty list of arrival intervals [ns] (population std dev)."""
    count = len(intervals_ns)
    mean_ns = sum(intervals_ns) / count
    std_ns = math.sqrt(sum((x - mean_ns) ** 2 for x in intervals_ns) / count)
    rate_hz = 1e9 / mean_ns if mean_ns > 0 else 0.0
    return RateStats(
        rate_hz, min(intervals_ns) * 1e-9, max(intervals_ns) * 1e-9, std_ns * 1e-9, count
    )
