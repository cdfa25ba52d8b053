"""Tests of remote_terminal: answers exactly per MIL-STD-1553B and ignores other addresses."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_joint_sim.remote_terminal import (
    RESET_BUSY_S,
    JointRtApplication,
    LinkFaults,
    RemoteTerminal,
    corrupt_answer,
)
from hrm_joint_sim.servo import Servo, ServoConfig, ServoFaultInjection
from hrm_msgs_py.errors import ConfigError, ParityError, SyncError
from hrm_msgs_py.mil1553 import (
    Bus,
    BusSegment,
    CommandWord,
    ModeCode,
    StatusWord,
    bc_segment,
    decode_rt_segment,
)
from hrm_msgs_py.rig_protocol import (
    JointCommand,
    JointMode,
    decode_joint_telemetry,
    encode_joint_command,
    joint_command_word,
    joint_telemetry_word,
)

RT = 3


def _terminal(position_rad: float = 0.25) -> RemoteTerminal:
    return RemoteTerminal(RT, JointRtApplication(Servo(ServoConfig(), position_rad)))


def _command_segment(rt: int = RT, position_rad: float = 0.1) -> BusSegment:
    return bc_segment(
        joint_command_word(rt),
        encode_joint_command(JointCommand(JointMode.TRACK, position_rad, 0.0)),
    )


def test_telemetry_poll_answers_status_and_six_data_words_in_protocol_units():
    """SA 2 transmit: clean status word of RT 3 and telemetry decoding to the joint angle."""
    answer = _terminal(0.25).on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 70.0123)
    content = decode_rt_segment(answer, 6, RT)
    assert content.status == StatusWord(RT)
    telemetry = decode_joint_telemetry(content.data)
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


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 31).filter(lambda a: a != RT), st.booleans())
def test_other_addresses_are_ignored(address, transmit):
    """A command to another RT gets no answer and changes nothing."""
    terminal = _terminal()
    command = (
        CommandWord.data_transfer(address, transmit, 2 if transmit else 1, 6 if transmit else 5)
        if address != 31
        else (CommandWord.mode(31, ModeCode.SYNCHRONIZE))
    )
    data = () if transmit or address == 31 else (0,) * 5
    before = terminal.application.servo.state()
    assert terminal.on_bc_segment(Bus.A, bc_segment(command, data), 0.0) is None or (address == 31)
    assert terminal.application.servo.state() == before
    if address != 31:
        assert sum(terminal.counts.values()) == 0


def test_rt_segments_on_the_bus_are_ignored():
    """Another terminal's answer is not a command."""
    assert (
        _terminal().on_bc_segment(Bus.A, BusSegment('rt', (StatusWord(RT).to_wire(),)), 0.0)
        is None
    )


def test_bad_data_word_parity_sets_message_error_and_suppresses_the_status():
    """Parity error in a data word: no answer; TRANSMIT STATUS WORD then reports ME."""
    terminal = _terminal()
    good = _command_segment()
    corrupted = BusSegment('bc', (*good.words[:2], good.words[2] ^ 1, *good.words[3:]))
    assert terminal.on_bc_segment(Bus.A, corrupted, 0.0) is None
    assert terminal.application.servo.commands_accepted == 0
    answer = terminal.on_bc_segment(
        Bus.A, bc_segment(CommandWord.mode(RT, ModeCode.TRANSMIT_STATUS_WORD)), 0.0
    )
    assert decode_rt_segment(answer).status == StatusWord(RT, message_error=True)
    answer = terminal.on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 0.0)
    assert not decode_rt_segment(answer).status.message_error


def test_bad_command_word_parity_gets_no_answer():
    """A corrupted command word is not answered (the RT cannot trust the address)."""
    good = _command_segment()
    corrupted = BusSegment('bc', (good.words[0] ^ (1 << 16), *good.words[1:]))
    terminal = _terminal()
    assert terminal.on_bc_segment(Bus.A, corrupted, 0.0) is None
    assert sum(terminal.counts.values()) == 0


def test_undecodable_joint_command_answers_message_error_and_changes_nothing():
    """A mode value the joint does not know: status with ME, command refused and flagged."""
    terminal = _terminal()
    words = encode_joint_command(JointCommand(JointMode.TRACK, 0.1, 0.0))
    words[0] = 7
    answer = terminal.on_bc_segment(Bus.A, bc_segment(joint_command_word(RT), words), 0.0)
    assert decode_rt_segment(answer).status == StatusWord(RT, message_error=True)
    servo = terminal.application.servo
    assert servo.commands_accepted == 0 and servo.commands_rejected == 1


@pytest.mark.parametrize(
    'command',
    [
        CommandWord.data_transfer(RT, False, 1, 4),  # wrong word count for SA 1
        CommandWord.data_transfer(RT, True, 5, 6),  # unimplemented subaddress
        CommandWord.mode(RT, ModeCode.INITIATE_SELF_TEST),  # unsupported mode code
    ],
)
def test_illegal_commands_answer_message_error_without_data(command):
    """Illegal command: status word with message error, no data words."""
    data = () if command.transmit else (0,) * command.data_word_count
    answer = _terminal().on_bc_segment(Bus.A, bc_segment(command, data), 0.0)
    assert answer.words == (StatusWord(RT, message_error=True).to_wire(),)


def test_broadcast_sync_sets_broadcast_received_without_an_answer():
    """Broadcast SYNCHRONIZE WITH DATA: no answer, BCR in the next status, data recorded."""
    terminal = _terminal()
    sync = CommandWord.mode(31, ModeCode.SYNCHRONIZE_WITH_DATA_WORD)
    assert terminal.on_bc_segment(Bus.A, bc_segment(sync, (42,)), 0.0) is None
    assert terminal.application.sync_word == 42
    status_query = bc_segment(CommandWord.mode(RT, ModeCode.TRANSMIT_STATUS_WORD))
    assert decode_rt_segment(terminal.on_bc_segment(Bus.A, status_query, 0.0)).status == (
        StatusWord(RT, broadcast_received=True)
    )
    poll = terminal.on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 0.0)
    assert decode_rt_segment(poll).status == StatusWord(RT)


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


def test_reset_answers_then_is_busy_for_a_while():
    """RESET REMOTE TERMINAL: status, then busy (data suppressed) for RESET_BUSY_S."""
    terminal = _terminal()
    reset = bc_segment(CommandWord.mode(RT, ModeCode.RESET_REMOTE_TERMINAL))
    assert terminal.on_bc_segment(Bus.A, reset, 1.0).words == (StatusWord(RT).to_wire(),)
    poll = bc_segment(joint_telemetry_word(RT))
    busy = terminal.on_bc_segment(Bus.A, poll, 1.0 + RESET_BUSY_S / 2)
    assert busy.words == (StatusWord(RT, busy=True).to_wire(),)
    assert len(terminal.on_bc_segment(Bus.A, poll, 1.0 + RESET_BUSY_S * 2).words) == 7


def test_transmit_last_command_returns_the_previous_command_word():
    """TRANSMIT LAST COMMAND: previous status and the previous command word as data."""
    terminal = _terminal()
    terminal.on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 0.0)
    answer = terminal.on_bc_segment(
        Bus.A, bc_segment(CommandWord.mode(RT, ModeCode.TRANSMIT_LAST_COMMAND)), 0.0
    )
    assert decode_rt_segment(answer, 1, RT).data == (joint_telemetry_word(RT).to_bits(),)


def test_transmitter_shutdown_silences_the_other_bus_until_override():
    """TRANSMITTER SHUTDOWN on A silences B; OVERRIDE on A restores it."""
    terminal = _terminal()
    poll = bc_segment(joint_telemetry_word(RT))
    terminal.on_bc_segment(
        Bus.A, bc_segment(CommandWord.mode(RT, ModeCode.TRANSMITTER_SHUTDOWN)), 0.0
    )
    assert terminal.on_bc_segment(Bus.B, poll, 0.0) is None
    assert terminal.on_bc_segment(Bus.A, poll, 0.0) is not None
    terminal.on_bc_segment(
        Bus.A, bc_segment(CommandWord.mode(RT, ModeCode.OVERRIDE_TRANSMITTER_SHUTDOWN)), 0.0
    )
    assert terminal.on_bc_segment(Bus.B, poll, 0.0) is not None


def test_injected_link_faults_silence_the_terminal():
    """no_response silences both buses; dead_bus 'a' only bus A, and the answers on B carry
    the terminal flag (its built-in test knows its transceiver A is dead); healthy: no flag."""
    terminal = _terminal()
    poll = bc_segment(joint_telemetry_word(RT))
    assert not decode_rt_segment(
        terminal.on_bc_segment(Bus.A, poll, 0.0), 6, RT
    ).status.terminal_flag
    terminal.set_faults(LinkFaults(dead_bus='a'))
    assert terminal.on_bc_segment(Bus.A, poll, 0.0) is None
    answer = terminal.on_bc_segment(Bus.B, poll, 0.0)
    assert answer is not None
    assert decode_rt_segment(answer, 6, RT).status.terminal_flag
    terminal.set_faults(LinkFaults(no_response=True))
    assert terminal.on_bc_segment(Bus.B, poll, 0.0) is None


def test_word_errors_corrupt_every_nth_answer_on_their_bus_only():
    """word_error_every=3 on bus B: answers 3 and 6 on B fail to decode with the injected
    error (ParityError / SyncError), the others and every answer on A decode."""
    for kind, error in (('parity', ParityError), ('sync', SyncError)):
        terminal = _terminal()
        terminal.set_faults(
            LinkFaults(word_error_bus='b', word_error_kind=kind, word_error_every=3)
        )
        poll = bc_segment(joint_telemetry_word(RT))
        failed = []
        for index in range(1, 7):
            decode_rt_segment(terminal.on_bc_segment(Bus.A, poll, 0.0), 6, RT)
            try:
                decode_rt_segment(terminal.on_bc_segment(Bus.B, poll, 0.0), 6, RT)
            except error:
                failed.append(index)
        assert failed == [3, 6] and terminal.counts[f'b:{kind}_errors_sent'] == 2


def test_corrupt_answer_changes_only_the_parity_or_the_sync_bits():
    """A parity error flips bit 16 of the last word; a sync error flips both sync halves of
    the status word; nothing else changes."""
    answer = _terminal().on_bc_segment(Bus.A, bc_segment(joint_telemetry_word(RT)), 0.0)
    parity = corrupt_answer(answer, 'parity')
    assert [a ^ b for a, b in zip(answer.words, parity.words, strict=True)] == [0] * 6 + [1 << 16]
    sync = corrupt_answer(answer, 'sync')
    assert [a ^ b for a, b in zip(answer.words, sync.words, strict=True)] == [0b11 << 17] + [0] * 6


@pytest.mark.parametrize(
    'faults, name',
    [
        ({'dead_bus': 'c'}, 'fault_dead_bus'),
        ({'word_error_bus': 'A'}, 'fault_word_error_bus'),
        ({'word_error_kind': 'crc'}, 'fault_word_error_kind'),
        ({'word_error_every': 0}, 'fault_word_error_every'),
        ({'word_error_every': True}, 'fault_word_error_every'),
    ],
)
def test_bad_fault_values_are_refused(faults, name):
    """A bad injected link fault is a ConfigError naming its parameter."""
    with pytest.raises(ConfigError, match=name):
        LinkFaults(**faults)
