"""Tests of bus_monitor (core): pairing segments into transfers, lines, errors, no-responses."""

import pytest

from hrm_msgs_py.bus_monitor import BusMonitor, format_message
from hrm_msgs_py.errors import EncodeRangeError, ParityError, SegmentOrderError
from hrm_msgs_py.mil1553 import Bus, BusSegment, CommandWord, StatusWord, bc_segment, rt_segment
from hrm_msgs_py.protocol import ground_bus, joint_bus, states

COMMAND = joint_bus.JointCommand(states.JointMode.TRACK, 0.5, -0.25)


def _monitor():
    return BusMonitor('joint', Bus.A, response_timeout_s=0.1)


def test_command_and_answer_make_one_line():
    """BC->RT joint command then its status: one event with decoded values and the status."""
    monitor = _monitor()
    assert (
        monitor.on_segment(bc_segment(joint_bus.joint_command_word(3), COMMAND.to_words()), 1.0)
        == []
    )
    (event,) = monitor.on_segment(rt_segment(StatusWord(3)), 1.001)
    assert event.line == (
        '[joint A] t=1.000000 BC->RT RT03 R SA01 WC5 | status RT03 ok | '
        'JointCommand(mode=TRACK position_rad=0.500000 '
        'velocity_rad_s=-0.250000)'
    )
    assert event.decoded == COMMAND
    assert monitor.counts['transfers'] == 1


def test_telemetry_poll_decoded_from_rt_data():
    """RT->BC telemetry: the data come from the RT segment and decode to JointTelemetry."""
    monitor = _monitor()
    telemetry = joint_bus.JointTelemetry(1.0, 0.0, states.JointFault.SPEED_LIMIT, 12)
    monitor.on_segment(bc_segment(joint_bus.joint_telemetry_word(2)), 0.0)
    (event,) = monitor.on_segment(
        rt_segment(StatusWord(2, service_request=True), telemetry.to_words()), 0.0
    )
    assert event.decoded == telemetry
    assert 'status RT02 SR' in event.line and 'faults=SPEED_LIMIT' in event.line
    assert monitor.counts['flag:service_request'] == 1


def test_no_response_by_timeout():
    """An unanswered command ends as NO RESPONSE once it has waited the response timeout."""
    monitor = _monitor()
    monitor.on_segment(bc_segment(joint_bus.joint_telemetry_word(2)), 0.0)
    assert monitor.poll(0.05) == []
    (event,) = monitor.poll(0.1)
    assert event.line.endswith('| NO RESPONSE') and event.transfer.no_response
    assert monitor.counts['no_responses'] == 1


def test_back_to_back_commands_pair_by_address_oldest_first():
    """A frame's commands sent at once: answers close the oldest open transfer of their RT;
    the RT that stays silent times out alone."""
    monitor = _monitor()
    telemetry = joint_bus.JointTelemetry(0.5, 0.0)
    monitor.on_segment(bc_segment(joint_bus.joint_command_word(3), COMMAND.to_words()), 0.0)
    monitor.on_segment(bc_segment(joint_bus.joint_telemetry_word(3)), 0.0)
    monitor.on_segment(bc_segment(joint_bus.joint_telemetry_word(4)), 0.0)
    (first,) = monitor.on_segment(rt_segment(StatusWord(3)), 0.001)
    assert first.decoded == COMMAND
    (second,) = monitor.on_segment(rt_segment(StatusWord(3), telemetry.to_words()), 0.002)
    assert second.decoded == telemetry
    (silent,) = monitor.poll(0.2)
    assert 'RT04' in silent.line and silent.transfer.no_response
    assert monitor.counts['transfers'] == 3 and monitor.counts['no_responses'] == 1


def test_bad_segments_give_errors_and_change_nothing():
    """A corrupted or unexpected segment is an error line; the open transfer stays open."""
    monitor = _monitor()
    monitor.on_segment(bc_segment(joint_bus.joint_telemetry_word(2)), 0.0)
    good = rt_segment(StatusWord(2), joint_bus.JointTelemetry(0.0, 0.0).to_words())
    corrupted = BusSegment('rt', (good.words[0] ^ 1, *good.words[1:]))
    (event,) = monitor.on_segment(corrupted, 0.001)
    assert isinstance(event.error, ParityError) and 'ERROR in RT segment: ParityError' in (
        event.line
    )
    (event,) = monitor.on_segment(rt_segment(StatusWord(3), (0,) * 6), 0.001)
    assert event.error is not None
    (event,) = monitor.on_segment(good, 0.002)
    assert event.transfer is not None and event.error is None
    (event,) = monitor.on_segment(good, 0.003)
    assert isinstance(event.error, SegmentOrderError)
    assert monitor.counts['errors'] == 3 and monitor.counts['transfers'] == 1


def test_broadcast_and_unknown_subaddress():
    """A broadcast completes at once; an unknown subaddress shows its raw data words."""
    monitor = _monitor()
    (event,) = monitor.on_segment(
        bc_segment(CommandWord.data_transfer(31, False, 9, 2), (0x12, 0xABCD)), 0.0
    )
    assert event.line.endswith('| data=[0x0012 0xABCD]')
    assert event.line.startswith('[joint A] t=0.000000 BCAST BC->RT RT31 R SA09 WC2')


def test_bad_data_of_a_known_subaddress():
    """Well-formed words that are not a valid rig message give a DATA ERROR in the line."""
    monitor = _monitor()
    monitor.on_segment(bc_segment(joint_bus.joint_command_word(1), (9, 0, 0, 0, 0)), 0.0)
    (event,) = monitor.on_segment(rt_segment(StatusWord(1)), 0.0)
    assert '| DATA ERROR WordFormatError' in event.line
    assert monitor.counts['error:WordFormatError'] == 1


def test_constructor_checks_and_format():
    """Bad bus kind or timeout are refused; format_message prints enums and 6-decimal floats."""
    with pytest.raises(EncodeRangeError):
        BusMonitor('air', Bus.A, 0.1)
    with pytest.raises(EncodeRangeError):
        BusMonitor('joint', Bus.A, 0.0)
    assert format_message(ground_bus.RigCommandMessage(states.RigCommand.RUN, 4)) == (
        'RigCommandMessage(command=RUN sequence=4)'
    )
