"""Tests of hrm_ros2cli.rate_stats: ros2cli's `topic hz` statistics and report cadence."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_ros2cli.rate_stats import RateMonitor, RateStats, interval_stats


def test_format_is_ros2cli_two_lines() -> None:
    """The report text matches ros2cli's format string digit for digit."""
    stats = RateStats(20.0371, 0.0481, 0.0532, 0.000861, 22)
    assert stats.format() == (
        'average rate: 20.037\n\tmin: 0.048s max: 0.053s std dev: 0.00086s window: 22'
    )


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(st.integers(1, 10**9), min_size=1, max_size=50))
def test_interval_stats_agree_with_direct_formulas(intervals: list[int]) -> None:
    """Rate is 1/mean interval, spread is the population standard deviation."""
    stats = interval_stats(intervals)
    mean = sum(intervals) / len(intervals)
    assert stats.rate_hz == pytest.approx(1e9 / mean, rel=1e-12)
    assert stats.std_dev_s == pytest.approx(
        math.sqrt(sum((x - mean) ** 2 for x in intervals) / len(intervals)) * 1e-9,
        rel=1e-9,
        abs=1e-18,
    )
    assert (stats.min_s, stats.max_s, stats.window) == (
        min(intervals) * 1e-9,
        max(intervals) * 1e-9,
        len(intervals),
    )


def test_reports_once_per_second_of_arrivals() -> None:
    """A 20 Hz stream gives its first report after ~1 s and the next one a second later."""
    monitor = RateMonitor()
    reports = []
    for i in range(1, 61):
        monitor.add(i * 50_000_000)
        stats = monitor.report()
        if stats is not None:
            reports.append((i, stats))
    assert [i for i, _ in reports] == [22, 42]
    assert reports[0][1].rate_hz == pytest.approx(20.0, rel=1e-12)
    assert reports[0][1].window == 21


def test_window_keeps_the_latest_intervals() -> None:
    """With window 3 only the last three intervals count."""
    monitor = RateMonitor(window_size=3)
    for t_ms in (1000, 1100, 1300, 1600, 2000):
        monitor.add(t_ms * 1_000_000)
    assert monitor.report() is None  # the first call only starts the report clock
    monitor.add(3_500_000_000)
    stats = monitor.report()
    assert stats is not None and stats.window == 3
    assert (stats.min_s, stats.max_s) == (300_000_000 * 1e-9, 1_500_000_000 * 1e-9)


def test_clock_reset_restarts() -> None:
    """A zero clock flags a reset and drops the collected intervals."""
    monitor = RateMonitor()
    monitor.add(5)
    monitor.add(10)
    monitor.add(0)
    assert monitor.time_reset
    assert monitor.report() is None


def test_window_must_be_positive() -> None:
    """A window below one message is refused with the value in the message."""
    with pytest.raises(ValueError, match='got 0'):
        RateMonitor(0)
