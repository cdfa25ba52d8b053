"""Tests of errors: one base class, and each error keeps its data and names it."""

import inspect

from hrm_msgs_py import errors


def test_every_error_derives_from_link_error():
    """All exception classes of the module are LinkError subclasses."""
    classes = [
        c for _n, c in inspect.getmembers(errors, inspect.isclass) if issubclass(c, Exception)
    ]
    assert len(classes) >= 15
    assert all(issubclass(c, errors.LinkError) for c in classes)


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
