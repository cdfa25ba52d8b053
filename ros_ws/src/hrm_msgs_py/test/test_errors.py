"""Tests of errors: two flat families (link input, misuse), each error keeps its data."""

import inspect

from hrm_msgs_py import errors

MISUSE = {'EncodeRangeError', 'ConfigError', 'KeyFileError', 'UnknownTopicError'}


def test_link_input_and_misuse_are_separate_families():
    """Bad link input is a LinkError; misuse is a UsageError (a ValueError), never a LinkError,
    so `except LinkError` does not swallow a programming or configuration error."""
    classes = {
        n: c
        for n, c in inspect.getmembers(errors, inspect.isclass)
        if issubclass(c, Exception) and c.__module__ == errors.__name__
    }
    assert len(classes) >= 19
    for name, cls in classes.items():
        if name in MISUSE:
            assert issubclass(cls, errors.UsageError) and not issubclass(cls, errors.LinkError)
        elif name not in ('LinkError', 'UsageError'):
            assert issubclass(cls, errors.LinkError) and not issubclass(cls, ValueError), name
    assert issubclass(errors.UsageError, ValueError)


def test_config_error_names_parameter_value_and_expectation():
    """The message and attributes name the parameter, its value and what was expected."""
    error = errors.ConfigError('watchdog_s', -1.0, 'in [0.1, 60] s')
    assert (error.parameter, error.value, error.expected) == ('watchdog_s', -1.0, 'in [0.1, 60] s')
    assert str(error) == 'parameter watchdog_s=-1.0 is invalid: expected in [0.1, 60] s'


def test_errors_carry_their_data():
    """The offending values are attributes and appear in the message."""
    error = errors.ParityError(0x12345, 1, 0)
    assert (error.raw, error.parity_bit, error.expected_parity_bit) == (0x12345, 1, 0)
    assert '0x12345' in str(error)
    mismatch = errors.WordCountMismatch(5, 3, 'joint command')
    assert (mismatch.expected, mismatch.actual) == (5, 3) and 'joint command' in str(mismatch)
    crc = errors.CrcError(1, 2, 40)
    assert '0x00000001' in str(crc) and crc.length == 40
    replay = errors.ReplayError(7, 3, 9, 'sequence already accepted')
    assert replay.sequence == 3 and replay.highest_sequence == 9
