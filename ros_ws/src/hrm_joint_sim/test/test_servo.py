"""Tests of servo: limits never exceeded, bounded speed/acceleration, quantization, watchdog."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_joint_sim.servo import Servo, ServoConfig, ServoFaultInjection
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.protocol.joint_bus import JointCommand
from hrm_msgs_py.protocol.states import JointFault, JointMode

CONFIG = ServoConfig(
    position_min_rad=-0.5,
    position_max_rad=0.4,
    speed_limit_rad_s=0.2,
    accel_limit_rad_s2=0.5,
    step_s=0.01,
    watchdog_s=0.3,
)


def _trace(servo: Servo, commands: list[tuple[float, float, float]], period_s: float):
    """Apply (time, position, velocity) TRACK commands, stepping; returns (p, v) per step."""
    samples = []
    t = 0.0
    for position, velocity, hold_s in commands:
        servo.command(JointCommand(JointMode.TRACK, position, velocity), t)
        end = t + hold_s
        while t < end:
            t += period_s
            servo.advance_to(t)
            state = servo.state()
            samples.append((state.position_rad, state.velocity_rad_s))
    return samples


command_lists = st.lists(
    st.tuples(st.floats(-2.0, 2.0), st.floats(-1.0, 1.0), st.floats(0.01, 1.5)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=60, deadline=None)
@given(command_lists, st.floats(-0.5, 0.4))
def test_limits_speed_and_acceleration_hold_for_any_commands(commands, start_rad):
    """Position stays in the hard limits; |v| <= limit; |dv| <= a*dt at every step."""
    servo = Servo(CONFIG, start_rad)
    previous_v = 0.0
    for position, velocity in _trace(servo, commands, CONFIG.step_s):
        assert CONFIG.position_min_rad <= position <= CONFIG.position_max_rad
        assert abs(velocity) <= CONFIG.speed_limit_rad_s + 1e-12
        assert abs(velocity - previous_v) <= CONFIG.accel_limit_rad_s2 * CONFIG.step_s + 1e-12
        previous_v = velocity


def test_tracks_a_reachable_set_point_to_encoder_resolution():
    """A set-point inside the limits is reached to within one encoder step."""
    servo = Servo(CONFIG, 0.0)
    for k in range(400):
        servo.command(JointCommand(JointMode.TRACK, 0.3, 0.0), k * 0.05)
    servo.advance_to(20.0)
    state = servo.state()
    assert abs(state.measured_rad - 0.3) <= CONFIG.encoder_lsb_rad
    assert abs(state.position_rad - 0.3) <= CONFIG.encoder_lsb_rad


def test_encoder_reading_is_quantized():
    """The measured angle is a whole multiple of the encoder LSB, within LSB/2 of the truth."""
    config = ServoConfig(encoder_lsb_rad=2.0**-10)
    servo = Servo(config, 0.123456)
    state = servo.state()
    counts = state.measured_rad / config.encoder_lsb_rad
    assert counts == round(counts)
    assert abs(state.measured_rad - 0.123456) <= config.encoder_lsb_rad / 2


def test_watchdog_holds_and_flags_when_commands_stop():
    """No command for watchdog_s: the joint stops within the acceleration limit and flags."""
    servo = Servo(CONFIG, 0.0)
    servo.command(JointCommand(JointMode.TRACK, 0.0, 0.2), 0.0)
    servo.advance_to(CONFIG.watchdog_s - 0.02)
    assert not servo.faults() & JointFault.WATCHDOG_HOLD
    servo.advance_to(CONFIG.watchdog_s + 0.02)
    assert servo.faults() & JointFault.WATCHDOG_HOLD
    assert servo.state().mode is JointMode.HOLD
    servo.advance_to(5.0)
    resting = servo.state()
    assert resting.velocity_rad_s == pytest.approx(0.0, abs=1e-9)
    servo.advance_to(10.0)
    assert servo.state().position_rad == pytest.approx(resting.position_rad, abs=1e-9)
    servo.command(JointCommand(JointMode.TRACK, resting.position_rad, 0.0), 10.0)
    assert not servo.faults() & JointFault.WATCHDOG_HOLD


def test_hold_command_stops_at_the_braking_point():
    """HOLD while moving at full speed stops about v^2/(2a) further, then stays."""
    config = ServoConfig(speed_limit_rad_s=0.2, accel_limit_rad_s2=0.5, step_s=0.001)
    servo = Servo(config, 0.0)
    for k in range(100):
        servo.command(JointCommand(JointMode.TRACK, 0.2 * k * 0.02, 0.2), k * 0.02)
    moving = servo.state()
    assert moving.velocity_rad_s == pytest.approx(0.2, abs=1e-3)
    servo.command(JointCommand(JointMode.HOLD, 0.0, 0.0), 2.0)
    servo.advance_to(6.0)
    stop = moving.measured_rad + 0.2**2 / (2 * 0.5)
    assert servo.state().position_rad == pytest.approx(stop, abs=0.01)


def test_stuck_joint_does_not_move_and_reports_tracking_error():
    """fault_stuck: the position stays put and TRACKING_ERROR (a servo fault) is reported."""
    servo = Servo(CONFIG, 0.1)
    servo.set_injection(ServoFaultInjection(stuck=True))
    for k in range(40):
        servo.command(JointCommand(JointMode.TRACK, min(0.1 + 0.01 * k, 0.35), 0.0), k * 0.05)
    assert servo.state().position_rad == 0.1
    assert servo.faults() & JointFault.TRACKING_ERROR
    assert servo.subsystem_fault()


def test_jam_in_motion_is_a_stall_within_the_stall_time():
    """A joint jammed while it moves at full speed reports TRACKING_ERROR once the drive has
    demanded motion without an encoder step for stall_time_s, not before."""
    servo = Servo(CONFIG, 0.0)
    servo.command(JointCommand(JointMode.TRACK, 0.0, 0.2), 0.0)
    servo.advance_to(1.0)
    assert not servo.faults() & JointFault.TRACKING_ERROR
    servo.set_injection(ServoFaultInjection(stuck=True))
    servo.command(JointCommand(JointMode.TRACK, servo.state().measured_rad, 0.2), 1.0)
    servo.advance_to(1.0 + CONFIG.stall_time_s - CONFIG.step_s / 2)
    assert not servo.faults() & JointFault.TRACKING_ERROR
    servo.advance_to(1.0 + CONFIG.stall_time_s + CONFIG.step_s / 2)
    assert servo.faults() & JointFault.TRACKING_ERROR and servo.subsystem_fault()


@pytest.mark.parametrize('start_rad, velocity_rad_s', [(0.0, 0.2), (0.0, -0.2), (0.39, 0.2)])
def test_free_joint_starting_or_pushing_at_a_limit_is_no_stall(start_rad, velocity_rad_s):
    """From rest at full demand (the acceleration ramp moves an encoder step at once), and
    held against the hard limit (the braking cap takes the demand away): never a stall."""
    servo = Servo(CONFIG, start_rad)
    for k in range(100):
        t = 0.01 * k
        servo.command(
            JointCommand(JointMode.TRACK, start_rad + velocity_rad_s * t, velocity_rad_s), t
        )
        assert not servo.faults() & JointFault.TRACKING_ERROR, t


def test_drifting_encoder_disagrees_with_the_motor_side_after_limit_over_rate():
    """Drift 0.02 rad/s, mismatch limit 1 mrad: ENCODER after ~0.05 s of drift, not before."""
    servo = Servo(CONFIG, 0.0)
    servo.command(JointCommand(JointMode.HOLD, 0.0, 0.0), 0.0)
    servo.advance_to(0.5)
    assert not servo.faults() & JointFault.ENCODER
    servo.set_injection(ServoFaultInjection(drift_rad_s=0.02))
    servo.advance_to(0.5 + 0.04)
    assert not servo.faults() & JointFault.ENCODER
    servo.advance_to(0.5 + 0.06)
    assert servo.faults() & JointFault.ENCODER and servo.subsystem_fault()
    held_rad = servo.state().position_rad  # the loop now closes on the motor-side encoder
    servo.advance_to(3.0)
    assert servo.state().position_rad == pytest.approx(held_rad, abs=1e-4)
    assert servo.state().measured_rad == pytest.approx(servo.state().position_rad, abs=1e-5)
    assert servo.faults() & JointFault.ENCODER


def test_large_step_caught_up_at_full_speed_is_not_a_tracking_error():
    """A far set-point approached at the speed limit is not a tracking fault."""
    servo = Servo(CONFIG, -0.4)
    for k in range(30):
        servo.command(JointCommand(JointMode.TRACK, 0.35, 0.0), k * 0.05)
        assert not servo.faults() & JointFault.TRACKING_ERROR, k


def test_undetected_drift_moves_the_true_joint_while_the_reading_tracks():
    """Encoder drift below the cross-check's limit: the reading stays on the set-point, the
    true angle walks away (what a drifting encoder does to a loop closed on it)."""
    servo = Servo(dataclasses.replace(CONFIG, encoder_mismatch_limit_rad=1.0), 0.0)
    servo.set_injection(ServoFaultInjection(drift_rad_s=0.01))
    for k in range(100):
        servo.command(JointCommand(JointMode.TRACK, 0.0, 0.0), k * 0.05)
    state = servo.state()
    assert abs(state.measured_rad) < 0.002
    assert state.position_rad == pytest.approx(-0.01 * 4.95, abs=0.003)


def test_set_point_beyond_the_limit_is_clipped_and_flagged():
    """A command past the hard limit stops at the limit with POSITION_LIMIT set."""
    servo = Servo(CONFIG, 0.3)
    for k in range(200):
        servo.command(JointCommand(JointMode.TRACK, 2.0, 0.0), k * 0.05)
    assert servo.state().position_rad == pytest.approx(CONFIG.position_max_rad, abs=1e-6)
    assert servo.state().position_rad <= CONFIG.position_max_rad
    assert servo.faults() & JointFault.POSITION_LIMIT


@pytest.mark.parametrize(
    'field,value',
    [
        ('speed_limit_rad_s', 0.0),
        ('step_s', math.nan),
        ('position_min_rad', 1.0),
        ('watchdog_s', -1.0),
    ],
)
def test_bad_config_names_the_field(field, value):
    """An invalid config value raises ConfigError naming that field."""
    with pytest.raises(ConfigError) as info:
        ServoConfig(**{field: value})
    assert info.value.parameter == field


def test_initial_position_outside_limits_is_refused():
    """A start angle beyond the hard limits is a ConfigError."""
    with pytest.raises(ConfigError, match='initial_position_rad'):
        Servo(CONFIG, 0.41)
