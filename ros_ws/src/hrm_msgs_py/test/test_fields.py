"""Tests of protocol.fields, the field-table machinery, on small messages of its own: every wire
type round-trips through words or bytes, and its limits, NaN, wrong lengths and misdeclared
tables are refused with the documented errors."""

import math
from enum import IntEnum, IntFlag

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py.errors import (
    EncodeRangeError,
    LengthError,
    PayloadError,
    UnknownTypeError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.protocol import states, udp
from hrm_msgs_py.protocol.buses import bus_messages
from hrm_msgs_py.protocol.fields import (
    F64,
    U8,
    U16,
    U32,
    U64,
    Angle,
    BytePayload,
    Bytes,
    Enum,
    Flags,
    Float64,
    JointMask,
    Nested,
    Text,
    Vector,
    Velocity,
    WordMessage,
    wire,
)
from hrm_msgs_py.protocol.joint_codec import ANGLE_LSB_RAD, VELOCITY_LSB_RAD_S


class Colour(IntEnum):
    RED = 1
    GREEN = 2


class Bits(IntFlag):
    LOW = 0x0001
    HIGH = 0x8000


class Pair(WordMessage, name='pair'):
    left: int = wire(U16)
    right: int = wire(U16, default=0)


class Words(WordMessage, name='test words'):
    count: int = wire(U16)
    colour: Colour = wire(Enum(Colour))
    bits: Bits = wire(Flags(Bits))
    mask: int = wire(JointMask(3), label='joint set')
    angle_rad: float = wire(Angle)
    speeds_rad_s: tuple[float, ...] = wire(Vector(Velocity, 2))
    pair: Pair = wire(Nested(Pair))


class Head(BytePayload, name='HEAD'):
    small: int = wire(U8)
    medium: int = wire(U16)
    large: int = wire(U32)
    huge: int = wire(U64)
    colour: Colour = wire(Enum(Colour, bits=8))
    bits: Bits = wire(Flags(Bits))
    mask: int = wire(JointMask(3, bits=8))
    ratio: float = wire(Float64(0.0, 1.0))
    values: tuple[float, ...] = wire(Vector(F64, 2))


class Tagged(BytePayload, name='TAGGED'):
    number: int = wire(U32)
    text: str = wire(Text, default='')


class Blob(BytePayload, name='BLOB'):
    data: bytes = wire(Bytes)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
words_messages = st.builds(
    Words,
    st.integers(0, 0xFFFF),
    st.sampled_from(list(Colour)),
    st.integers(0, 0xFFFF).map(Bits),
    st.integers(0, 7),
    st.floats(-7.9, 7.9),
    st.tuples(st.floats(-127.0, 127.0), st.floats(-127.0, 127.0)),
    st.builds(Pair, st.integers(0, 0xFFFF), st.integers(0, 0xFFFF)),
)
heads = st.builds(
    Head,
    st.integers(0, 0xFF),
    st.integers(0, 0xFFFF),
    st.integers(0, 2**32 - 1),
    st.integers(0, 2**64 - 1),
    st.sampled_from(list(Colour)),
    st.integers(0, 0xFFFF).map(Bits),
    st.integers(0, 7),
    st.floats(0.0, 1.0),
    st.tuples(finite, finite),
)


def test_tables_come_from_the_declarations():
    """Word counts and struct formats are the sums of the fields' wire types."""
    assert [f.name for f in Words.FIELDS][:3] == ['count', 'colour', 'bits']
    assert Words.WORDS == 1 + 1 + 1 + 1 + 2 + 4 + 2
    assert Head.HEAD.format == '<BHIQBHBd2d'
    assert Tagged.HEAD.format == '<I' and Blob.HEAD.size == 0


@given(words_messages)
def test_word_messages_round_trip(message):
    """Every word wire type: words in 0..0xFFFF, decode(encode(m)) == m up to the joint LSBs."""
    words = message.to_words()
    assert len(words) == Words.WORDS and all(0 <= w <= 0xFFFF for w in words)
    decoded = Words.from_words(words)
    assert abs(decoded.angle_rad - message.angle_rad) <= ANGLE_LSB_RAD / 2
    for got, sent in zip(decoded.speeds_rad_s, message.speeds_rad_s, strict=True):
        assert abs(got - sent) <= VELOCITY_LSB_RAD_S / 2
    assert (decoded.count, decoded.colour, decoded.bits, decoded.mask, decoded.pair) == (
        message.count,
        message.colour,
        message.bits,
        message.mask,
        message.pair,
    )
    assert Words.from_words(decoded.to_words()) == decoded


@given(heads, st.integers(0, 2**32 - 1), st.text(max_size=50), st.binary(max_size=50))
def test_byte_payloads_round_trip(head, number, text, data):
    """Every byte wire type and both tails: from_bytes(to_bytes(p)) == p, exactly."""
    assert len(head.to_bytes()) == Head.HEAD.size
    assert Head.from_bytes(head.to_bytes()) == head
    assert Tagged.from_bytes(Tagged(number, text).to_bytes()) == Tagged(number, text)
    assert Blob.from_bytes(Blob(data).to_bytes()) == Blob(data)


def _head(**changes):
    fields = dict(small=0, medium=0, large=0, huge=0, colour=1, bits=0, mask=0, ratio=0.5)
    return Head(**{**fields, 'values': (0.0, 0.0), **changes})


@pytest.mark.parametrize(
    'field, maximum',
    [('small', 0xFF), ('medium', 0xFFFF), ('large', 2**32 - 1), ('huge', 2**64 - 1)],
)
def test_unsigned_limits(field, maximum):
    """0 and 2**bits - 1 are kept; -1, 2**bits and booleans are refused, naming the range."""
    assert getattr(_head(**{field: maximum}), field) == maximum
    for bad in (-1, maximum + 1, True, 1.0):
        with pytest.raises(EncodeRangeError) as raised:
            _head(**{field: bad})
        assert (raised.value.name, raised.value.minimum, raised.value.maximum) == (
            field,
            0,
            maximum,
        )


def test_enum_flags_and_mask_limits():
    """Enums take members or their values, flags keep unnamed bits, masks stop at the last
    joint; anything else is refused when built, and as words on decode."""
    assert _head(colour=2).colour is Colour.GREEN
    assert int(_head(bits=0x0F00).bits) == 0x0F00
    assert _head(mask=7).mask == 7
    for field, bad in (('colour', 3), ('bits', 0x10000), ('mask', 8), ('mask', -1)):
        with pytest.raises(EncodeRangeError):
            _head(**{field: bad})
    good = Words(0, Colour.RED, Bits.LOW, 0, 0.0, (0.0, 0.0), Pair(1)).to_words()
    with pytest.raises(WordFormatError, match='test words colour: not a Colour'):
        Words.from_words([good[0], 3, *good[2:]])
    with pytest.raises(WordFormatError, match='test words: joint set beyond joint 3'):
        Words.from_words([*good[:3], 8, *good[4:]])


def test_floats_refuse_nan_infinity_and_out_of_bounds():
    """NaN and infinities are refused by every float type, bounds by Float64, the codec's
    range by Angle and Velocity; vector elements are named by index."""
    for bad in (math.nan, math.inf, -math.inf, True, '1'):
        with pytest.raises(EncodeRangeError) as raised:
            _head(ratio=bad)
        assert raised.value.name == 'ratio'
    with pytest.raises(EncodeRangeError) as raised:
        _head(ratio=1.5)
    assert (raised.value.minimum, raised.value.maximum) == (0.0, 1.0)
    with pytest.raises(EncodeRangeError) as raised:
        _head(values=(0.0, math.nan))
    assert raised.value.name == 'values[1]'
    pair = Pair(0)
    with pytest.raises(EncodeRangeError) as raised:
        Words(0, 1, 0, 0, math.nan, (0.0, 0.0), pair)
    assert raised.value.name == 'angle_rad'
    with pytest.raises(EncodeRangeError):
        Words(0, 1, 0, 0, 8.0, (0.0, 0.0), pair)
    with pytest.raises(EncodeRangeError) as raised:
        Words(0, 1, 0, 0, 0.0, (0.0, 200.0), pair)
    assert raised.value.name == 'velocity_rad_s'
    assert Words(0, 1, 0, 0, 1, (0, 0), pair).angle_rad == 1.0


def test_vectors_and_nested_messages_checked():
    """A vector of the wrong length, or a nested field of another type, is refused."""
    with pytest.raises(EncodeRangeError) as raised:
        _head(values=(0.0,) * 3)
    assert (raised.value.name, raised.value.value) == ('len(values)', 3)
    with pytest.raises(EncodeRangeError):
        Words(0, 1, 0, 0, 0.0, (0.0, 0.0), (0, 0))


def test_wrong_lengths_refused():
    """A word count or a byte length other than the table's is refused before any field."""
    good = Words(0, Colour.RED, Bits.LOW, 0, 0.0, (0.0, 0.0), Pair(1)).to_words()
    for words in (good[:-1], [*good, 0]):
        with pytest.raises(WordCountMismatch, match='test words'):
            Words.from_words(words)
    with pytest.raises(WordFormatError, match='data word value'):
        Words.from_words([0x10000, *good[1:]])
    data = _head().to_bytes()
    for bad in (data[:-1], data + b'\x00', b''):
        with pytest.raises(LengthError, match='HEAD payload'):
            Head.from_bytes(bad)
    with pytest.raises(LengthError, match='>= 4'):
        Tagged.from_bytes(b'\x00' * 3)
    with pytest.raises(LengthError, match='>= 6'):
        Tagged.from_bytes(b'\x00' * 5)
    with pytest.raises(LengthError):
        Tagged.from_bytes(Tagged(1, 'abc').to_bytes()[:-1])


def test_decoded_values_a_field_refuses_are_payload_errors():
    """Bytes of the right length with a bad value or bad UTF-8 are a PayloadError naming it."""
    data = bytearray(_head().to_bytes())
    data[15] = 9  # the colour byte
    with pytest.raises(PayloadError) as raised:
        Head.from_bytes(bytes(data))
    assert (raised.value.type_name, raised.value.field) == ('HEAD', 'colour')
    with pytest.raises(PayloadError) as raised:
        Tagged.from_bytes(b'\x01\x00\x00\x00\x01\x00\xff')
    assert raised.value.field == 'text'
    with pytest.raises(EncodeRangeError):
        Tagged(1, 'x' * 0x10000).to_bytes()


def test_misdeclared_tables_refused():
    """A field without wire(), a word message with a byte-only field and a tail before the
    last field are refused when the class is defined."""
    with pytest.raises(TypeError, match='wire'):

        class NoWire(WordMessage):
            value: int = 0

    with pytest.raises(TypeError, match='data words'):

        class FloatWords(WordMessage):
            value: float = wire(F64)

    with pytest.raises(TypeError, match='payload head'):

        class EarlyTail(BytePayload):
            text: str = wire(Text)
            number: int = wire(U8)


def test_unknown_types_and_buses_refused():
    """An undefined type code or bus kind is an UnknownTypeError listing the known ones."""
    with pytest.raises(UnknownTypeError) as raised:
        udp.decode_payload(99, b'')
    assert raised.value.known[0] == 'TASK_CHUNK' and len(raised.value.known) == 13
    with pytest.raises(UnknownTypeError) as raised:
        bus_messages('air')
    assert raised.value.known == ('joint', 'ground')


def test_a_type_code_is_taken_once():
    """Declaring a second payload class with a type code in use is refused."""
    with pytest.raises(TypeError, match='type code 2'):

        class Restart(udp.Payload, code=2, name='RESTART'):
            task_id: int = wire(U32)

    assert udp.PAYLOAD_CLASSES[udp.MessageType.START] is udp.Start


def test_message_types_come_from_the_payload_classes():
    """MessageType, PAYLOAD_CLASSES and OPERATOR_COMMAND_TYPES agree with each class's
    declaration: code order for the enum, definition order for the classes."""
    assert [int(t) for t in udp.MessageType] == list(range(1, 14))
    for message_type, cls in udp.PAYLOAD_CLASSES.items():
        assert cls.TYPE is message_type and message_type.name == cls.NAME
        assert (message_type in udp.OPERATOR_COMMAND_TYPES) == cls.OPERATOR_COMMAND
    assert list(udp.PAYLOAD_CLASSES)[5] is udp.MessageType.HEARTBEAT


def test_scalar_floats_are_named_after_their_field():
    """A non-finite scalar float is named after its field (the tables' rule; before them the
    UDP sim time was 'sim_time_s[0]' and the STATUS floats one composite name)."""
    seven = (0.0,) * 7
    with pytest.raises(EncodeRangeError) as raised:
        udp.JointCommandSet(math.nan, seven, seven)
    assert raised.value.name == 'sim_time_s'
    with pytest.raises(EncodeRangeError) as raised:
        udp.Status(1, states.TaskState.RUNNING, 0.5, math.inf, 0.0)
    assert raised.value.name == 'min_clearance_m'
