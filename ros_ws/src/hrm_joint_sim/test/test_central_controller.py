"""Tests of central_controller: tracking through the buses, watchdog, e-stop, faults, ground RT."""

import math

import numpy as np
import pytest
from joint_sim_harness import Rig

from hrm_joint_sim.central_controller import CentralConfig, frame_stamp_s, position_at_stamp
from hrm_joint_sim.servo import ServoConfig, ServoFaultInjection
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import (
    Bus,
    LinkFaults,
    StatusWord,
    bc_segment,
    decode_bc_segment,
    decode_rt_segment,
)
from hrm_msgs_py.protocol.ground_bus import (
    GroundHealth,
    GroundJointCommands,
    GroundJointState,
    RigCommandMessage,
    ground_command_word,
)
from hrm_msgs_py.protocol.joint_bus import JointCommand
from hrm_msgs_py.protocol.states import JointFault, JointMode, RigCommand, RigState

SPEED = math.radians(2.0)
FRAME_S = 0.05
SERVO = ServoConfig()
RAMP_START_S = 0.1
"""The first frame polls the joints (HOLD until all answered); the ramp starts after it."""


def _ramp(rig: Rig, frames: int, isolated_mask: int = 0) -> None:
    """Command every joint on a 2 deg/s ramp starting at 0.1 s, one ground command per frame."""
    for _ in range(frames):
        t = rig.time_s
        rig.ground_command(
            [SPEED * max(t - RAMP_START_S, 0.0)] * 7,
            [SPEED if t >= RAMP_START_S else 0.0] * 7,
            isolated_mask,
        )
        rig.run_frame()


def _ramp_then_silence(rig: Rig, ramp_frames: int, silent_frames: int) -> None:
    """The ramp, then frames without a ground command: the watchdog holds the rig."""
    _ramp(rig, ramp_frames)
    for _ in range(silent_frames):
        rig.run_frame()
    assert rig.cc.rig_state is RigState.WATCHDOG_HOLD


def _target(t: float) -> float:
    return SPEED * max(t - RAMP_START_S, 0.0)


def _rig_command(rig: Rig, command: RigCommand, sequence: int) -> None:
    segment = bc_segment(
        ground_command_word(False, 2), RigCommandMessage(command, sequence).to_words()
    )
    rig.cc.on_ground_segment(Bus.A, segment, rig.time_s)


def test_joint_states_follow_a_ramp_within_limits():
    """Measured joints lag the 2 deg/s ramp by little and never exceed the speed limit."""
    rig = Rig()
    _ramp(rig, 100)
    assert rig.cc.rig_state is RigState.RUN
    last = rig.samples[-1]
    for q in last.positions_rad:
        assert q == pytest.approx(_target(last.time_s), abs=0.005)
    for sample in rig.samples:
        assert all(abs(v) <= SERVO.speed_limit_rad_s + 1e-12 for v in sample.velocities_rad_s)
    assert len(rig.samples) == 100


def test_watchdog_holds_every_joint_when_ground_commands_stop():
    """No new ground command for watchdog_s: WATCHDOG_HOLD and the arm comes to rest."""
    rig = Rig()
    _ramp_then_silence(rig, 40, 40)
    still = rig.samples[-1]
    assert all(abs(v) < 1e-9 for v in still.velocities_rad_s)
    rig.run_frame()
    assert rig.samples[-1].positions_rad == still.positions_rad


def test_repeated_sequence_does_not_feed_the_watchdog():
    """The same command sequence re-sent every frame still lets the watchdog expire."""
    rig = Rig()
    rig.ground_command([0.01] * 7, [0.0] * 7)
    rig.run_frame()
    for _ in range(15):
        rig.sequence -= 1
        rig.ground_command([0.01] * 7, [0.0] * 7)
        rig.run_frame()
    assert rig.cc.rig_state is RigState.WATCHDOG_HOLD
    assert rig.cc.counts['ground_commands_repeated'] == 15


def test_replayed_older_sequence_is_refused_with_message_error():
    """An older sequence answers ME and changes no set-point."""
    rig = Rig()
    rig.sequence = 10
    rig.ground_command([0.01] * 7, [0.0] * 7)
    old = GroundJointCommands(5, [0.5] * 7, [0.0] * 7)
    answer = rig.cc.on_ground_segment(
        Bus.B, bc_segment(ground_command_word(False, 1), old.to_words()), 0.0
    )
    assert decode_rt_segment(answer).status == StatusWord(10, message_error=True)
    assert rig.cc.counts['ground_commands_replayed'] == 1
    rig.run_frame()
    rig.run_frame()
    assert rig.cc.rig_state is RigState.RUN
    assert rig.cc.joint_command(1, rig.time_s).position_rad == pytest.approx(0.01)


def test_estop_is_latched_until_run():
    """ESTOP holds the arm even with fresh commands; RUN re-arms it."""
    rig = Rig()
    _ramp(rig, 10)
    _rig_command(rig, RigCommand.ESTOP, 1)
    _ramp(rig, 10)
    assert rig.cc.rig_state is RigState.ESTOP
    assert rig.cc.joint_command(1, rig.time_s).mode.name == 'HOLD'
    _rig_command(rig, RigCommand.RUN, 2)
    _ramp(rig, 1)
    assert rig.cc.rig_state is RigState.RUN


def test_joint3_dead_on_bus_a_is_retried_on_b_and_keeps_tracking():
    """Joint 3 no-response on A: retries counted on B, joint 3 still follows the ramp."""
    rig = Rig()
    rig.rts[2].set_faults(LinkFaults(dead_bus='a'))
    _ramp(rig, 60)
    assert rig.cc.rig_state is RigState.RUN
    assert rig.cc.bc.counts[Bus.B]['retries'] >= 1 and rig.cc.bc.preferred[3] is Bus.B
    assert rig.samples[-1].positions_rad[2] == pytest.approx(
        _target(rig.samples[-1].time_s), abs=0.005
    )
    health = rig.cc.ground_health()
    assert health.bus_b.retries >= 1 and health.bus_a.no_responses >= 1
    assert health.joints_online_mask == 0x7F


def test_standby_bus_dead_is_seen_by_the_terminal_flag_within_two_frames():
    """Joint 3's transceiver B dies while B is only the standby (no traffic on it): the
    terminal flag in its answers on A tells the central controller within 2 frames; it keeps
    tracking on A (the rig stays in RUN), and the flag clears once the transceiver is back."""
    rig = Rig()
    _ramp(rig, 20)
    assert rig.cc.joints[3].terminal_flag_since_s is None
    injected_s = rig.time_s
    rig.rts[2].set_faults(LinkFaults(dead_bus='b'))
    _ramp(rig, 2)
    flagged_s = rig.cc.joints[3].terminal_flag_since_s
    assert flagged_s is not None and flagged_s - injected_s <= 2 * FRAME_S + 1e-9
    _ramp(rig, 20)
    assert rig.cc.rig_state is RigState.RUN and rig.cc.bc.counts[Bus.B]['transfers'] == 0
    assert rig.samples[-1].positions_rad[2] == pytest.approx(
        _target(rig.samples[-1].time_s), abs=0.005
    )
    rig.rts[2].set_faults(LinkFaults())
    _ramp(rig, 1)
    assert rig.cc.joints[3].terminal_flag_since_s is None


def test_joint3_dead_on_both_buses_faults_the_rig_and_holds_the_others():
    """Joint 3 silent: offline after 3 frames, FAULT latched, every joint commanded HOLD."""
    rig = Rig()
    _ramp(rig, 20)
    rig.rts[2].set_faults(LinkFaults(no_response=True))
    _ramp(rig, 40)
    assert rig.cc.rig_state is RigState.FAULT
    assert 'joint3 offline' in rig.cc.last_fault_reason
    assert rig.cc.joints_online_mask() == 0x7F & ~0x04
    assert all(abs(v) < 1e-9 for i, v in enumerate(rig.samples[-1].velocities_rad_s) if i != 2)
    _rig_command(rig, RigCommand.RUN, 1)
    assert rig.cc.rig_state is RigState.FAULT
    rig.rts[2].set_faults(LinkFaults())
    _ramp(rig, 1)
    _rig_command(rig, RigCommand.RUN, 2)
    _ramp(rig, 1)
    assert rig.cc.rig_state is RigState.RUN


@pytest.mark.parametrize(
    'injection, bit',
    [
        (ServoFaultInjection(stuck=True), JointFault.TRACKING_ERROR),
        (ServoFaultInjection(drift_rad_s=0.02), JointFault.ENCODER),
    ],
)
def test_servo_fault_in_motion_faults_the_rig_within_two_frames(injection, bit):
    """Joint 3 jammed (a stall) or its encoder drifting mid-ramp: the fault bit reaches the
    central controller within 2 minor frames, FAULT is latched naming joint 3, every joint is
    commanded to hold and holds (the drifting one on its motor-side encoder); the same run
    twice gives the same bus traffic."""
    logs = []
    for _ in range(2):
        rig = Rig()
        _ramp(rig, 20)
        injected_s = rig.time_s
        servo = rig.rts[2].application.servo
        servo.advance_to(injected_s)  # as the node does: the fault starts now
        servo.set_injection(injection)
        seen_s = None
        for _ in range(10):
            _ramp(rig, 1)
            if seen_s is None and rig.cc.joints[3].faults & bit:
                seen_s = rig.cc.joints[3].servo_fault_since_s
        assert seen_s is not None and seen_s - injected_s <= 2 * FRAME_S + 1e-9
        assert rig.cc.rig_state is RigState.FAULT and 'joint3 fault' in rig.cc.last_fault_reason
        assert rig.cc.fault_latched_s - injected_s <= 2 * FRAME_S + 1e-9
        assert all(abs(v) < 1e-3 for v in rig.samples[-1].velocities_rad_s)  # holding
        logs.append([(send.bus, send.segment.words) for send in rig.bus_log])
    assert logs[0] == logs[1]


def test_rig_holds_until_every_joint_has_answered():
    """A joint that never answered keeps the rig in HOLD, not FAULT."""
    rig = Rig()
    rig.rts[6].set_faults(LinkFaults(no_response=True))
    _ramp(rig, 20)
    assert rig.cc.rig_state is RigState.HOLD and rig.cc.joints_online_mask() == 0x3F
    rig.rts[6].set_faults(LinkFaults())
    _ramp(rig, 2)
    assert rig.cc.rig_state is RigState.RUN


def _joint_commands(sends) -> list[tuple[int, JointCommand]]:
    """(RT address, command) of each JOINT COMMAND among BC sends."""
    heads = [decode_bc_segment(send.segment) for send in sends]
    return [
        (h.command.rt_address, JointCommand.from_words(h.data))
        for h in heads
        if not h.command.transmit and h.command.subaddress == 1
    ]


def test_a_command_that_ends_a_hold_is_sent_to_the_joints_at_once():
    """The first ground command after a hold goes to every joint as aperiodic transfers in the
    same instant, as TRACK; the terminals take it; while the rig runs nothing extra is sent."""
    rig = Rig()
    rig.run_frame()  # every joint has answered: HOLD until a command arrives
    assert rig.cc.rig_state is RigState.HOLD and rig.cc.send_on_new_command(rig.time_s) == []
    rig.time_s += 0.012  # mid-frame
    rig.ground_command([0.01 * j for j in range(7)], [0.0] * 7)
    sends = rig.cc.send_on_new_command(rig.time_s)
    assert rig.cc.rig_state is RigState.RUN and rig.cc.counts['aperiodic_starts'] == 1
    assert {send.bus for send in sends} == {Bus.A}
    commands = _joint_commands(sends)
    assert [rt for rt, _ in commands] == list(range(1, 8))
    for rt, command in commands:
        assert command.mode is JointMode.TRACK
        assert command.position_rad == pytest.approx(0.01 * (rt - 1), abs=1e-4)
    for send in sends:
        for terminal in rig.rts:
            answer = terminal.on_bc_segment(send.bus, send.segment, rig.time_s)
            if answer is not None:
                assert rig.cc.on_joint_segment(send.bus, answer, rig.time_s) == []
    assert rig.cc.bc.frame_done and rig.cc.bc.overruns == 0
    assert all(t.application.servo.state().mode is JointMode.TRACK for t in rig.rts)
    assert rig.cc.ground_joint_state().applied_sequence == rig.sequence
    rig.ground_command([0.01 * j for j in range(7)], [0.0] * 7)
    assert rig.cc.send_on_new_command(rig.time_s) == []  # running: the next frame carries it
    _rig_command(rig, RigCommand.RUN, 1)  # a new stream (the operator's START) while running
    rig.ground_command([0.02 * j for j in range(7)], [0.0] * 7)
    commands = _joint_commands(rig.cc.send_on_new_command(rig.time_s))
    assert [c.position_rad for _, c in commands] == pytest.approx(
        [0.02 * j for j in range(7)], abs=1e-4
    )
    rig.ground_command([0.03 * j for j in range(7)], [0.0] * 7)
    assert rig.cc.send_on_new_command(rig.time_s) == []


def test_no_command_at_once_while_latched_or_after_a_watchdog_hold_ends():
    """An e-stopped rig sends nothing on a new command; a watchdog hold ends at once."""
    rig = Rig()
    _ramp_then_silence(rig, 5, 12)
    rig.ground_command([0.0] * 7, [0.0] * 7)
    assert len(_joint_commands(rig.cc.send_on_new_command(rig.time_s))) == 7
    _rig_command(rig, RigCommand.ESTOP, 1)
    rig.run_frame()
    rig.ground_command([0.0] * 7, [0.0] * 7)
    assert rig.cc.send_on_new_command(rig.time_s) == []
    assert rig.cc.rig_state is RigState.ESTOP


def test_ground_state_and_health_answers_decode():
    """SA 3 and SA 4 polls answer decodable joint state and health from RT 10."""
    rig = Rig(initial_rad=(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7))
    rig.run_frame()
    state_answer = rig.cc.on_ground_segment(Bus.A, bc_segment(ground_command_word(True, 3)), 0.0)
    content = decode_rt_segment(state_answer, 30, 10)
    state = GroundJointState.from_words(content.data)
    assert state.positions_rad == pytest.approx((0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7), abs=1e-6)
    health_answer = rig.cc.on_ground_segment(Bus.B, bc_segment(ground_command_word(True, 4)), 0.0)
    health = GroundHealth.from_words(decode_rt_segment(health_answer, 17, 10).data)
    assert health.rig_state is RigState.HOLD and health.joints_online_mask == 0x7F
    assert rig.cc.ground_busy_us[Bus.A] == pytest.approx((1 + 1 + 30) * 20 + 8 + 4)


def _tracks_the_ramp_but(rig: Rig, joint: int) -> None:
    """Every joint but `joint` moves with the ramp again (at its speed: the ramp runs at the
    speed limit, so the time held is not made up); `joint` is at rest."""
    last = rig.samples[-1]
    for index, v in enumerate(last.velocities_rad_s):
        if index != joint - 1:
            assert v == pytest.approx(SPEED, rel=0.01), index + 1
    assert abs(last.velocities_rad_s[joint - 1]) < 1e-9


def test_isolated_stuck_joint_is_held_and_the_others_track_after_run():
    """Joint 3 jams mid-ramp: FAULT. Once the ground commands isolate joint 3, RUN clears the
    FAULT: joint 3 gets HOLD, so it never stalls (and faults the rig) again, while the others
    TRACK the ramp again."""
    rig = Rig()
    _ramp(rig, 20)
    servo = rig.rts[2].application.servo
    servo.advance_to(rig.time_s)
    servo.set_injection(ServoFaultInjection(stuck=True))
    _ramp(rig, 5)
    assert rig.cc.rig_state is RigState.FAULT and 'joint3 fault' in rig.cc.last_fault_reason
    _ramp(rig, 1, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.FAULT and rig.cc.is_isolated(3)
    _rig_command(rig, RigCommand.RUN, 2)
    assert rig.cc.rig_state is RigState.RUN and rig.cc.last_fault_reason == ''
    _ramp(rig, 40, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.RUN and rig.cc.counts['faults'] == 1
    assert rig.cc.joint_command(3, rig.time_s).mode is JointMode.HOLD
    assert rig.cc.joint_command(1, rig.time_s).mode is JointMode.TRACK
    _tracks_the_ramp_but(rig, 3)


def test_isolated_offline_joint_no_longer_keeps_the_rig_from_running():
    """Joint 3 silent: FAULT, and its health word carries OFFLINE (no other joint's does). RUN
    before the ground commands isolate joint 3 changes nothing; after, RUN clears the FAULT
    although joint 3 stays offline, and the others track."""
    rig = Rig()
    _ramp(rig, 20)
    rig.rts[2].set_faults(LinkFaults(no_response=True))
    _ramp(rig, 5)
    assert rig.cc.rig_state is RigState.FAULT
    faults = rig.cc.ground_health().joint_faults
    assert [bool(f & JointFault.OFFLINE) for f in faults] == [j == 2 for j in range(7)]
    _rig_command(rig, RigCommand.RUN, 1)
    assert rig.cc.rig_state is RigState.FAULT
    _ramp(rig, 1, isolated_mask=0b100)
    _rig_command(rig, RigCommand.RUN, 2)
    _ramp(rig, 40, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.RUN and rig.cc.joints_online_mask() == 0x7F & ~0x04
    assert rig.cc.ground_health().joint_faults[2] & JointFault.OFFLINE
    last = rig.samples[-1]
    assert all(
        v == pytest.approx(SPEED, rel=0.01)
        for index, v in enumerate(last.velocities_rad_s)
        if index != 2
    )


def test_isolating_one_joint_does_not_clear_the_fault_of_another():
    """Joint 3 isolated, then joint 5 goes silent: FAULT. Joint 5 answering again and RUN do not
    clear it (joint 5 faulted the rig and is not isolated); commands of a new task (no joint
    isolated) and RUN do, as before isolation existed."""
    rig = Rig()
    _ramp(rig, 20, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.RUN
    rig.rts[4].set_faults(LinkFaults(no_response=True))
    _ramp(rig, 5, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.FAULT and 'joint5 offline' in rig.cc.last_fault_reason
    rig.rts[4].set_faults(LinkFaults())
    _ramp(rig, 2, isolated_mask=0b100)
    _rig_command(rig, RigCommand.RUN, 1)
    _ramp(rig, 1, isolated_mask=0b100)
    assert rig.cc.rig_state is RigState.FAULT
    _ramp(rig, 1)
    _rig_command(rig, RigCommand.RUN, 2)
    _ramp(rig, 1)
    assert rig.cc.rig_state is RigState.RUN


@pytest.mark.parametrize(
    'kwargs,name',
    [
        ({'watchdog_s': 0.05}, 'watchdog_s'),
        ({'response_timeout_s': 0.03}, 'response_timeout_s'),
        ({'offline_after_frames': 0}, 'offline_after_frames'),
    ],
)
def test_bad_central_config_names_the_field(kwargs, name):
    """Out-of-range settings are ConfigErrors naming the parameter."""
    with pytest.raises(ConfigError) as info:
        CentralConfig(**kwargs)
    assert info.value.parameter == name


def test_late_frames_are_counted_as_missed():
    """Frames on time miss none; a frame started 3.2 periods after the last one missed 2."""
    rig = Rig()
    _ramp(rig, 10)
    assert rig.cc.counts['missed_frames'] == 0
    rig.time_s += 2.2 * rig.cc.config.schedule.minor_frame_s
    rig.run_frame()
    assert rig.cc.counts['missed_frames'] == 2
    assert rig.cc.counts['frames'] == 11


def test_frame_jitter_is_not_a_missed_frame():
    """A frame 0.6 periods late followed by one on schedule misses none."""
    rig = Rig()
    _ramp(rig, 5)
    frame_s = rig.cc.config.schedule.minor_frame_s
    rig.time_s += 0.6 * frame_s
    rig.run_frame()
    rig.time_s -= 0.6 * frame_s
    rig.run_frame()
    assert rig.cc.counts['missed_frames'] == 0


def test_stamped_positions_never_exceed_the_true_speed():
    """A joint moving at up to 2 deg/s with a fast-changing speed, sampled 0-40 ms after each
    frame's stamp (late answers, retries): positions brought to the stamps by
    position_at_stamp have finite differences within 2 deg/s; the velocity-only
    extrapolation it replaces exceeds it on the same samples."""
    rng = np.random.default_rng(4)
    limit = math.radians(2.0)
    fine_t = np.arange(0.0, 20.0, 0.005)
    speed = limit * (0.6 + 0.4 * np.sin(fine_t * 7.0) * np.sign(np.sin(fine_t * 1.3)))
    fine_q = np.concatenate([[0.0], np.cumsum(speed[:-1] * 0.005)])
    stamps = np.arange(0.1, 19.9, 0.05)
    sample_t = stamps + rng.uniform(0.0, 0.04, stamps.size)
    sample_q = np.interp(sample_t, fine_t, fine_q)
    sample_v = np.interp(sample_t, fine_t, speed)
    ours, extrapolated = [], []
    for k, stamp in enumerate(stamps):
        history = list(
            zip(sample_t[max(0, k - 3) : k + 1], sample_q[max(0, k - 3) : k + 1], strict=True)
        )
        ours.append(position_at_stamp(stamp, history, sample_v[k]))
        extrapolated.append(sample_q[k] - sample_v[k] * (sample_t[k] - stamp))
    fd = np.diff(ours) / np.diff(stamps)
    assert fd[1:].max() <= limit * (1 + 1e-9)
    assert (np.diff(extrapolated) / np.diff(stamps)).max() > limit * 1.01


def test_position_at_stamp_reaches_back_over_a_lagging_joint():
    """A stamp older than the last two samples interpolates between older ones; before the
    oldest it extrapolates along the velocity; at or after the newest it is the newest."""
    history = [(0.0, 0.0), (0.05, 0.1), (0.10, 0.3), (0.15, 0.4)]
    assert position_at_stamp(0.025, history, 9.0) == pytest.approx(0.05)
    assert position_at_stamp(0.125, history, 9.0) == pytest.approx(0.35)
    assert position_at_stamp(-0.01, history, 2.0) == pytest.approx(-0.02)
    assert position_at_stamp(0.15, history, 9.0) == 0.4


def test_frame_stamp_is_the_earliest_sample_unless_clocks_disagree():
    """The earliest sample time within one frame's spread; none when a joint's clock lags more
    than a frame (its state would be a guess); the frame start when no joint answered."""
    assert frame_stamp_s([1.02, 1.0, 1.03], 0.99, 0.05) == 1.0
    assert frame_stamp_s([1.0, 1.06], 0.99, 0.05) is None
    assert frame_stamp_s([], 0.99, 0.05) == 0.99
