"""Tests of joint_rt_application: the joint's SA 1 / SA 2 messages and BIT word behind its RT."""

import pytest

from hrm_joint_sim.joint_rt_application import JointRtApplication
from hrm_joint_sim.servo import Servo, ServoConfig, ServoFaultInjection
from hrm_msgs_py.mil1553 import (
    Bus,
    BusSegment,
    CommandWord,
    ModeCode,
    RemoteTerminal,
    StatusWord,
    bc_segment,
    decode_rt_segment,
)
from hrm_msgs_py.protocol.joint_bus import (
    JointCommand,
    JointTelemetry,
    joint_command_word,
    joint_telemetry_word,
)
from hrm_msgs_py.protocol.states import JointMode

RT = 3


def _terminal(position_rad: float = 0.25) -> RemoteTerminal:
    return RemoteTerminal(RT, JointRtApplication(Servo(ServoConfig(), position_rad)))


def _command_segment(rt: int = RT, position_rad: float = 0.1) -> BusSegment:
    return bc_segment(
        joint_command_word(rt),
        JointCommand(JointMode.TRACK, position_rad, 0.0).to_words(),
    )


def test_telemetry_poll_answers_status_and_six_data_words_in_protocol_units():
    """SA 2 transmit: clean status word of RT 3 and telemetry decoding to the joint angle."""
    answer = _terminal(0.25).on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 70.0123)
    content = decode_rt_segment(answer, 6, RT)
    assert content.status == StatusWord(RT)
    telemetry = JointTelemetry.from_words(content.data)
    assert abs(telemetry.position_rad - 0.25) <= 2.0**-20
    # The servo's own time: the last whole 5 ms step before the poll, in 0.1 ms ticks.
    assert telemetry.sample_time_ticks == 700100 % 65536


def test_joint_command_is_applied_and_acknowledged_with_status_only():
    """SA 1 receive: status word alone, and the servo tracks the commanded angle."""
    terminal = _terminal(0.0)
    answer = terminal.on_bc_segment(Bus.B, _command_segment(position_rad=0.01), 0.0)
    assert answer.words == (StatusWord(RT).to_wire(),)
    for k in range(1, 60):
        terminal.on_bc_segment(Bus.B, _command_segment(position_rad=0.01), k * 0.05)
    assert terminal.application.servo.state().position_rad == pytest.approx(0.01, abs=2.0**-19)


def test_undecodable_joint_command_answers_message_error_and_changes_nothing():
    """A mode value the joint does not know: status with ME, command refused and flagged."""
    terminal = _terminal()
    words = JointCommand(JointMode.TRACK, 0.1, 0.0).to_words()
    words[0] = 7
    answer = terminal.on_bc_segment(Bus.A, bc_segment(joint_command_word(RT), words), 0.0)
    assert decode_rt_segment(answer).status == StatusWord(RT, message_error=True)
    servo = terminal.application.servo
    assert servo.commands_accepted == 0 and servo.commands_rejected == 1


def test_servo_fault_raises_the_subsystem_flag_and_bit_word():
    """Stuck joint with a tracking error: SSF in the status, fault bits in the BIT word."""
    terminal = _terminal(0.0)
    servo = terminal.application.servo
    servo.set_injection(ServoFaultInjection(stuck=True))
    for k in range(80):
        terminal.on_bc_segment(Bus.A, _command_segment(position_rad=0.3), k * 0.05)
    answer = terminal.on_bc_segment(
        Bus.A, bc_segment(CommandWord.mode(RT, ModeCode.TRANSMIT_BIT_WORD)), 4.0
    )
    content = decode_rt_segment(answer, 1, RT)
    assert content.status == StatusWord(RT, subsystem_flag=True)
    assert content.data == (int(servo.faults()),)
    assert content.data[0] & 0x0004


def test_other_joints_commands_leave_the_servo_unchanged():
    """A command to another joint's RT gets no answer and leaves this servo as it was."""
    terminal = _terminal()
    before = terminal.application.servo.state()
    assert terminal.on_bc_segment(Bus.A, _command_segment(rt=RT + 1), 0.0) is None
    assert terminal.application.servo.state() == before


def test_a_corrupted_joint_command_is_not_applied():
    """Parity error in a data word of a joint command: no answer, the servo takes nothing."""
    terminal = _terminal()
    good = _command_segment()
    corrupted = BusSegment('bc', (*good.words[:2], good.words[2] ^ 1, *good.words[3:]))
    assert terminal.on_bc_segment(Bus.A, corrupted, 0.0) is None
    assert terminal.application.servo.commands_accepted == 0
