"""Tests of diagnostics: one status builder, status names from node name and subject."""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus

from hrm_msgs_py.diagnostics import (
    JOINT_BUS_STATUS,
    LOCKSTEP_CLOCK_STATUS,
    WARN,
    compact_values,
    diagnostic_array,
    diagnostic_status,
    joint_subject,
    sorted_values,
    status_name,
    subject_of,
)
from hrm_msgs_py.mil1553 import Bus


def test_status_keeps_level_name_and_values_in_order():
    """Level, name and id as given; values as strings in the mapping's order."""
    status = diagnostic_status('n', 'hw', WARN, 'msg', {'b': 2, 'a': 1.5})
    assert (status.level, status.name, status.hardware_id) == (DiagnosticStatus.WARN, 'n', 'hw')
    assert status.message == 'msg'
    assert [(kv.key, kv.value) for kv in status.values] == [('b', '2'), ('a', '1.5')]
    array = diagnostic_array(Time(sec=1), [status])
    assert array.status[0].name == 'n' and array.header.stamp.sec == 1


def test_sorted_and_compact_values():
    """sorted_values sorts by key; compact_values also shows floats with 6 digits."""
    values = {'b': 1.23456789, 'a': 2}
    assert list(sorted_values(values).items()) == [('a', 2), ('b', 1.23456789)]
    status = diagnostic_status('n', 'hw', WARN, 'm', compact_values(values))
    assert [(kv.key, kv.value) for kv in status.values] == [('a', '2'), ('b', '1.23457')]


def test_status_names_read_back_their_subject():
    """A status is '<node>: <subject>'; subject_of gives the subject back."""
    name = status_name('central_controller', JOINT_BUS_STATUS[Bus.B])
    assert name == 'central_controller: joint bus B'
    assert subject_of(name) == 'joint bus B'
    assert subject_of(status_name('sim_clock', LOCKSTEP_CLOCK_STATUS)) == 'lockstep clock'
    assert joint_subject(3) == 'joint3' and subject_of('no subject') == ''
