"""Tests of carrier: bus segments to (label, data) of the UInt32MultiArray and back."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py.carrier import segment_from_array, segment_to_array
from hrm_msgs_py.errors import LengthError, WordFormatError
from hrm_msgs_py.mil1553 import BusSegment


@given(st.sampled_from(['bc', 'rt']), st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=33))
def test_round_trip(source, words):
    """segment_from_array(*segment_to_array(s)) == s, raw words kept (even corrupted ones)."""
    segment = BusSegment(source, tuple(words))
    label, data = segment_to_array(segment)
    assert label == source and data == words
    assert segment_from_array(label, data) == segment


def test_bad_carriers_refused():
    """Unknown label, non-u32 element and empty data raise their specific errors."""
    with pytest.raises(WordFormatError):
        segment_from_array('', [1])
    with pytest.raises(WordFormatError):
        segment_from_array('bc', [2**32])
    with pytest.raises(LengthError):
        segment_from_array('rt', [])
