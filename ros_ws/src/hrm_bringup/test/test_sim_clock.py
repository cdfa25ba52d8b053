"""Tests of sim_clock: wall -> sim mapping, pause/resume and factor changes without a jump."""

import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_bringup.sim_clock import SimClock, SimClockError


def test_running_clock_scales_wall_time_by_the_factor():
    """sim = (wall - wall0) * rtf."""
    clock = SimClock(100.0, real_time_factor=10.0)
    assert clock.now_sim_s(100.0) == 0.0
    assert clock.now_sim_s(101.5) == pytest.approx(15.0)


def test_pause_freezes_and_resume_continues_from_the_same_time():
    """Paused time stands still; resume continues without a jump."""
    clock = SimClock(0.0, real_time_factor=2.0)
    clock.pause(1.0)
    assert clock.now_sim_s(5.0) == pytest.approx(2.0)
    clock.resume(5.0)
    assert clock.now_sim_s(5.0) == pytest.approx(2.0)
    assert clock.now_sim_s(6.0) == pytest.approx(4.0)


def test_start_paused_stays_at_zero_until_resumed():
    """start paused: 0 until resume, then runs."""
    clock = SimClock(0.0, paused=True)
    assert clock.now_sim_s(10.0) == 0.0
    clock.resume(10.0)
    assert clock.now_sim_s(11.0) == pytest.approx(1.0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 10.0), st.floats(0.01, 100.0),
                          st.sampled_from(['rtf', 'pause', 'resume'])), min_size=1, max_size=10))
def test_changes_never_jump_and_time_never_goes_back(events):
    """Across any sequence of changes sim time is continuous and monotonic."""
    clock = SimClock(0.0)
    wall = 0.0
    previous = clock.now_sim_s(wall)
    for dt, rtf, kind in events:
        wall += dt
        before = clock.now_sim_s(wall)
        assert before >= previous
        if kind == 'rtf':
            clock.set_real_time_factor(rtf, wall)
        elif kind == 'pause':
            clock.pause(wall)
        else:
            clock.resume(wall)
        assert clock.now_sim_s(wall) == pytest.approx(before, abs=1e-9)
        previous = before


def test_wall_clock_stepping_back_does_not_move_sim_time_back():
    """A wall reading before the anchor gives the last simulated time, not an earlier one."""
    clock = SimClock(10.0)
    assert clock.now_sim_s(12.0) == pytest.approx(2.0)
    assert clock.now_sim_s(11.0) == pytest.approx(2.0)


@pytest.mark.parametrize('rtf', [0.0, -1.0, float('nan'), float('inf'), 1e6, True])
def test_bad_factor_is_refused_naming_the_parameter(rtf):
    """A factor outside (0, 1000] raises SimClockError naming real_time_factor."""
    with pytest.raises(SimClockError) as info:
        SimClock(0.0, real_time_factor=rtf)
    assert info.value.parameter == 'real_time_factor'


def test_core_does_not_import_rclpy():
    """hrm_bringup.sim_clock is pure Python."""
    code = 'import hrm_bringup.sim_clock, sys; assert "rclpy" not in sys.modules'
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 0


def test_max_step_slows_down_instead_of_jumping():
    """Read late, the clock advances one max step and then runs on from there (the lag is
    dropped); read on time it is the plain wall-clock map."""
    clock = SimClock(0.0, 1.0, max_step_s=0.02)
    assert clock.now_sim_s(0.01) == pytest.approx(0.01)
    assert clock.now_sim_s(0.10) == pytest.approx(0.03)  # 90 ms late: one step of 20 ms
    assert clock.now_sim_s(0.11) == pytest.approx(0.04)
    assert SimClock(0.0, 1.0).now_sim_s(0.10) == pytest.approx(0.10)
    with pytest.raises(SimClockError):
        SimClock(0.0, 1.0, max_step_s=0.0)
