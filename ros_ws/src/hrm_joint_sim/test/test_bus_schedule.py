"""Tests of bus_schedule: every slot present, health spread over the major frame, loads fit."""

import pytest

from hrm_joint_sim.bus_schedule import (
    ScheduleConfig,
    TransferKind,
    major_frame_utilization,
    minor_frame,
    schedule_load,
    transfer_joint,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import frame_load, transfer_time_us


def test_every_minor_frame_commands_and_polls_every_joint_once():
    """Each minor frame holds one command and one poll per joint, command first."""
    config = ScheduleConfig()
    for index in range(2 * config.frames_per_major):
        transfers = minor_frame(config, index)
        for joint in config.joints:
            kinds = [
                t.kind
                for t in transfers
                if transfer_joint(t) == joint and t.kind is not TransferKind.HEALTH_BIT
            ]
            assert kinds == [TransferKind.JOINT_COMMAND, TransferKind.TELEMETRY_POLL]


def test_sync_once_and_each_rt_health_checked_once_per_major_frame():
    """One broadcast sync (frame 0) and one BIT-word query per RT in each major frame."""
    config = ScheduleConfig()
    frames = [minor_frame(config, i) for i in range(config.frames_per_major)]
    syncs = [i for i, f in enumerate(frames) for t in f if t.kind is TransferKind.SYNC]
    health = sorted(
        transfer_joint(t) for f in frames for t in f if t.kind is TransferKind.HEALTH_BIT
    )
    assert syncs == [0]
    assert health == list(config.joints)
    assert max(sum(t.kind is TransferKind.HEALTH_BIT for t in f) for f in frames) == 1


def test_busiest_frame_load_is_the_hand_computed_value_and_fits():
    """Frame 0 or 1: 7*(148+168) + 68 us + 15 gaps of 4 us = 2340 us = 4.68 % of 50 ms."""
    load = schedule_load(ScheduleConfig())
    assert load.nominal.busy_us == pytest.approx(7 * (148 + 168) + 68 + 15 * 4)
    assert load.nominal.utilization == pytest.approx(0.0468)
    assert load.nominal.fits and load.worst_case_retries.fits


def test_worst_case_with_retries_adds_a_timed_out_attempt_per_transfer():
    """Worst case = nominal + each addressed transfer's no-response time plus a gap."""
    config = ScheduleConfig()
    frame = minor_frame(config, 1)
    extra = sum(transfer_time_us(t.command, responded=False) + 4 for t in frame)
    nominal = frame_load([transfer_time_us(t.command) for t in frame], config.minor_frame_s)
    assert schedule_load(config).worst_case_retries.busy_us == pytest.approx(
        nominal.busy_us + extra
    )


def test_a_frame_too_short_does_not_fit():
    """At 2 ms minor frames the schedule's 2.34 ms no longer fits (the check can fail)."""
    config = ScheduleConfig(minor_frame_s=0.002, major_frame_s=0.02)
    assert not schedule_load(config).nominal.fits


def test_major_frame_utilization_averages_the_minor_frames():
    """Average over 20 frames: 19 frames of 7 joints' pairs, one sync, seven BIT queries."""
    config = ScheduleConfig()
    busy = 20 * (7 * (148 + 168 + 8)) + (40 + 4) + 7 * (68 + 4)
    assert major_frame_utilization(config) == pytest.approx(busy / 1e6)


@pytest.mark.parametrize(
    'kwargs,name',
    [
        ({'minor_frame_s': 0.0}, 'minor_frame_s'),
        ({'major_frame_s': 0.33}, 'major_frame_s'),
        ({'major_frame_s': 0.3}, 'major_frame_s'),
        ({'joints': (8,)}, 'joints'),
    ],
)
def test_bad_schedule_config_names_the_field(kwargs, name):
    """A frame that is not a whole multiple (or too short for the health slots) is refused."""
    with pytest.raises(ConfigError) as info:
        ScheduleConfig(**kwargs)
    assert info.value.parameter == name
