"""Tests of the lockstep clock's pacing core (hrm_bringup.sim_clock.Pacer)."""

import subprocess
import sys

import pytest

from hrm_bringup.sim_clock import Pacer
from hrm_msgs_py.errors import ConfigError


def test_paced_instants_are_released_at_the_factor():
    """Factor 4: an instant 2 s after the first is released 0.5 s of wall time later."""
    pacer = Pacer(4.0)
    assert pacer.release_wall_s(10.0, 100.0) == 100.0  # the first instant anchors
    assert pacer.release_wall_s(12.0, 100.1) == pytest.approx(100.5)
    assert pacer.release_wall_s(11.0, 100.2) == pytest.approx(100.25)


def test_unpaced_releases_at_once_and_pause_releases_nothing():
    pacer = Pacer(0.0)
    assert pacer.release_wall_s(1e6, 3.0) == 3.0
    pacer.pause()
    assert pacer.release_wall_s(0.0, 3.0) is None
    pacer.resume()
    assert pacer.release_wall_s(5.0, 4.0) == 4.0


def test_a_graph_slower_than_the_factor_re_anchors_instead_of_rushing():
    pacer = Pacer(1.0, max_lag_s=0.2)
    pacer.release_wall_s(0.0, 0.0)
    assert pacer.release_wall_s(1.0, 5.0) == 5.0  # 4 s late: released now, anchored here
    assert pacer.release_wall_s(2.0, 5.0) == pytest.approx(6.0)  # paced again from there


def test_factor_change_and_resume_re_anchor_without_a_jump():
    pacer = Pacer(1.0)
    pacer.release_wall_s(0.0, 0.0)
    pacer.set_real_time_factor(10.0)
    assert pacer.release_wall_s(1.0, 0.5) == 0.5
    assert pacer.release_wall_s(2.0, 0.5) == pytest.approx(0.6)
    pacer.pause()
    pacer.resume()
    assert pacer.release_wall_s(3.0, 9.0) == 9.0


@pytest.mark.parametrize('rtf', [-1.0, float('nan'), float('inf'), 1e6, True, '2'])
def test_bad_factor_is_refused_naming_the_parameter(rtf):
    with pytest.raises(ConfigError) as info:
        Pacer(rtf)
    assert info.value.parameter == 'real_time_factor'
    with pytest.raises(ConfigError):
        Pacer(1.0).set_real_time_factor(rtf)


def test_core_does_not_import_rclpy():
    """hrm_bringup.sim_clock and hrm_msgs_py.lockstep are pure Python."""
    code = (
        'import hrm_bringup.sim_clock, hrm_msgs_py.lockstep, sys; '
        'assert "rclpy" not in sys.modules'
    )
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 0
