"""Field tables: each link message's layout written once, as data (after scapy's `fields_desc`).

A message is a frozen dataclass whose fields are declared with `wire(...)`: name, wire type and,
through the wire type, the range check. Everything else comes from that one table:

- validation: building a message checks and normalises every field, in order (EncodeRangeError
  naming the field), then the message's own `check` for rules across fields;
- 1553B data words (`WordMessage.to_words` / `from_words`): fields in order, a value of two
  words high word first; WordCountMismatch and WordFormatError on decode;
- UDP payload bytes (`BytePayload.to_bytes` / `from_bytes`): the fixed fields as one
  little-endian `struct`, then at most one variable tail (`Bytes`, `Text`) as the last field;
  LengthError on a bad length, PayloadError for a decoded field its check refuses.

Wire types (words on the 1553B links / struct codes on the UDP link):

    Unsigned(bits)     1 word (16 bits)      B, H, I, Q   integer 0 .. 2**bits - 1
    Enum(E, bits)      1 word                B, H         a member of E
    Flags(F)           1 word                H            F of a u16
    JointMask(bits)    1 word                B, H         bit j-1 = joint j, joints 1..JOINT_COUNT
    Float64            -                     d            finite, optional bounds
    Angle, Velocity    2 words (joint_codec) -            finite, within the codec's range
    Vector(wire, n)    n times the element   n codes      n values, each checked as `name[i]`
    Nested(message)    the message's words   -            a message of that class
    Bytes, Text        -                     tail         bytes / u16 length + UTF-8

Dispatch (which class a subaddress or a type code stands for) is kept by the subclasses: the
buses in buses.py, the UDP type codes in udp.py. Pure Python (no rclpy).
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math
import struct
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, dataclass_transform

from hrm_msgs_py.errors import (
    EncodeRangeError,
    LengthError,
    PayloadError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.protocol import joint_codec


class Wire:
    """A wire type: the check of a field's value and how the value travels on each link."""

    words = 0
    """Data words on a 1553B link (0: not carried on one)."""
    codes = ''
    """`struct` codes in a UDP payload's fixed part ('': not carried there)."""
    items = 1
    """Values the codes pack (more than one for a vector)."""

    def check(self, value: Any, name: str) -> Any:
        """The value to store (normalised), or EncodeRangeError naming `name`."""
        raise NotImplementedError

    def to_words(self, value: Any) -> Sequence[int]:
        """Data words of a checked value."""
        raise TypeError(f'{type(self).__name__} is not carried in data words')

    def from_words(self, words: Sequence[int], context: str, label: str) -> Any:
        """Value from its data words (each 0..0xFFFF); WordFormatError naming `context` and
        `label` for words that are no value of this type."""
        raise TypeError(f'{type(self).__name__} is not carried in data words')

    def to_struct(self, value: Any) -> tuple:
        """Values for `struct.pack` of a checked value."""
        return (value,)

    def from_struct(self, items: tuple) -> Any:
        """Value (unchecked: the message's constructor checks it) from unpacked items."""
        return items[0]


class Unsigned(Wire):
    """An integer of `bits` bits within [minimum, maximum] (default: all of them), in one data
    word (16 bits) or one struct code; the base of the other integer types."""

    def __init__(self, bits: int, minimum: int = 0, maximum: int | None = None) -> None:
        self.minimum = minimum
        self.maximum = 2**bits - 1 if maximum is None else maximum
        self.words = 1 if bits == 16 else 0
        self.codes = {8: 'B', 16: 'H', 32: 'I', 64: 'Q'}[bits]

    def check(self, value: Any, name: str) -> Any:
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or not self.minimum <= value <= self.maximum
        ):
            raise EncodeRangeError(name, value, self.minimum, self.maximum)
        return value

    def to_words(self, value: int) -> tuple[int]:
        return (int(value),)

    def from_words(self, words: Sequence[int], context: str, label: str) -> Any:
        return words[0]


U8, U16, U32, U64 = Unsigned(8), Unsigned(16), Unsigned(32), Unsigned(64)


class Enum(Unsigned):
    """A member of an IntEnum, carried as its integer value."""

    def __init__(self, enum_type: type[enum.IntEnum], bits: int = 16) -> None:
        super().__init__(bits)
        self.enum_type = enum_type

    def check(self, value: Any, name: str) -> enum.IntEnum:
        try:
            return self.enum_type(value)
        except ValueError:
            raise EncodeRangeError(name, value, min(self.enum_type), max(self.enum_type)) from None

    def from_words(self, words: Sequence[int], context: str, label: str) -> enum.IntEnum:
        try:
            return self.enum_type(words[0])
        except ValueError:
            where = context if context.endswith(label) else f'{context} {label}'
            raise WordFormatError(words[0], f'{where}: not a {self.enum_type.__name__}') from None


class Flags(Unsigned):
    """An IntFlag of 16 bits (bits the type does not name are kept)."""

    def __init__(self, flag_type: type[enum.IntFlag]) -> None:
        super().__init__(16)
        self.flag_type = flag_type

    def check(self, value: Any, name: str) -> enum.IntFlag:
        return self.flag_type(super().check(int(value), name))

    def from_words(self, words: Sequence[int], context: str, label: str) -> enum.IntFlag:
        return self.flag_type(words[0])


class JointMask(Unsigned):
    """A bit mask of joints in a `bits`-bit field: bit j-1 = joint j, for joints 1..`joints`."""

    def __init__(self, joints: int, bits: int = 16) -> None:
        super().__init__(bits, maximum=2**joints - 1)
        self.joints = joints

    def from_words(self, words: Sequence[int], context: str, label: str) -> int:
        if words[0] > self.maximum:
            raise WordFormatError(words[0], f'{context}: {label} beyond joint {self.joints}')
        return words[0]


_NUMBERS = (int, float)


def finite(value: Any, name: str) -> float:
    """`value` as a float; EncodeRangeError unless it is a finite int or float (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, _NUMBERS) or not math.isfinite(value):
        raise EncodeRangeError(name, value, '-inf', 'inf (finite)')
    return float(value)


class Float64(Wire):
    """A finite IEEE 754 double, within [minimum, maximum] when bounds are given."""

    codes = 'd'

    def __init__(self, minimum: float = -math.inf, maximum: float = math.inf) -> None:
        self.minimum = minimum
        self.maximum = maximum

    def check(self, value: Any, name: str) -> float:
        value = finite(value, name)
        if not self.minimum <= value <= self.maximum:
            raise EncodeRangeError(name, value, self.minimum, self.maximum)
        return value


F64 = Float64()


class JointWords(Wire):
    """A joint quantity as a scaled 32-bit integer in two data words (see joint_codec)."""

    words = 2

    def __init__(
        self,
        encode: Callable[[float], tuple[int, int]],
        decode: Callable[[Sequence[int]], float],
    ) -> None:
        self.encode = encode
        self.decode = decode

    def check(self, value: Any, name: str) -> float:
        value = finite(value, name)
        self.encode(value)
        return value

    def to_words(self, value: float) -> tuple[int, int]:
        return self.encode(value)

    def from_words(self, words: Sequence[int], context: str, label: str) -> float:
        return self.decode(words)


Angle = JointWords(joint_codec.encode_angle_rad, joint_codec.decode_angle_rad)
Velocity = JointWords(joint_codec.encode_velocity_rad_s, joint_codec.decode_velocity_rad_s)


class Vector(Wire):
    """`count` values of one wire type, as a tuple."""

    def __init__(self, element: Wire, count: int) -> None:
        self.element = element
        self.count = count
        self.words = element.words * count
        self.codes = f'{count}{element.codes}' if element.codes else ''
        self.items = count
        size = element.words
        self._slices = tuple(slice(i * size, (i + 1) * size) for i in range(count))

    def check(self, value: Any, name: str) -> tuple:
        values = tuple(value)
        if len(values) != self.count:
            raise EncodeRangeError(f'len({name})', len(values), self.count, self.count)
        check = self.element.check
        return tuple([check(v, f'{name}[{i}]') for i, v in enumerate(values)])

    def to_words(self, value: tuple) -> list[int]:
        words: list[int] = []
        encode = self.element.to_words
        for item in value:
            words.extend(encode(item))
        return words

    def from_words(self, words: Sequence[int], context: str, label: str) -> tuple:
        decode = self.element.from_words
        return tuple([decode(words[part], context, label) for part in self._slices])

    def to_struct(self, value: tuple) -> tuple:
        return value

    def from_struct(self, items: tuple) -> tuple:
        return tuple(items)


class Nested(Wire):
    """A WordMessage inside another (its words in place)."""

    def __init__(self, message_type: type[WordMessage]) -> None:
        self.message_type = message_type
        self.words = message_type.WORDS

    def check(self, value: Any, name: str) -> WordMessage:
        if not isinstance(value, self.message_type):
            kind = self.message_type.__name__
            raise EncodeRangeError(name, value, kind, kind)
        return value

    def to_words(self, value: WordMessage) -> list[int]:
        return value.to_words()

    def from_words(self, words: Sequence[int], context: str, label: str) -> WordMessage:
        return self.message_type._from_checked_words(words)


class Tail(Wire):
    """The variable last field of a UDP payload (not part of the fixed `struct`)."""

    def pack(self, value: Any) -> bytes:
        """Bytes of a checked value."""
        raise NotImplementedError

    def unpack(self, data: bytes, offset: int, type_name: str, field: str) -> Any:
        """Value from the payload bytes from `offset` to the end (LengthError, PayloadError)."""
        raise NotImplementedError


class _Bytes(Tail):
    """The rest of the payload, as bytes."""

    def check(self, value: Any, name: str) -> bytes:
        if not isinstance(value, bytes):
            raise EncodeRangeError(name, type(value).__name__, 'bytes', 'bytes')
        return value

    def pack(self, value: bytes) -> bytes:
        return value

    def unpack(self, data: bytes, offset: int, type_name: str, field: str) -> bytes:
        return bytes(data[offset:])


class _Text(Tail):
    """A u16 length then that many bytes of UTF-8, ending the payload exactly."""

    _LENGTH = struct.Struct('<H')

    def check(self, value: Any, name: str) -> str:
        if not isinstance(value, str):
            raise EncodeRangeError(name, value, 'str', 'str')
        return value

    def pack(self, value: str) -> bytes:
        raw = value.encode('utf-8')
        if len(raw) > 0xFFFF:
            raise EncodeRangeError('text bytes', len(raw), 0, 0xFFFF)
        return self._LENGTH.pack(len(raw)) + raw

    def unpack(self, data: bytes, offset: int, type_name: str, field: str) -> str:
        start = offset + self._LENGTH.size
        if len(data) < start:
            raise LengthError(len(data), f'>= {start}', f'{type_name} payload')
        (length,) = self._LENGTH.unpack_from(data, offset)
        raw = data[start:]
        if len(raw) != length:
            raise LengthError(len(data), f'{start + length}', f'{type_name} payload')
        try:
            return raw.decode('utf-8')
        except UnicodeDecodeError as error:
            raise PayloadError(type_name, field, raw, f'not UTF-8: {error}') from None


Bytes, Text = _Bytes(), _Text()


@dataclasses.dataclass(frozen=True)
class Field:
    """One row of a message's table: name, wire type and the label errors use."""

    name: str
    wire: Wire
    label: str


def wire(wire_type: Wire, *, default: Any = dataclasses.MISSING, label: str = '') -> Any:
    """Declare a message field: its wire type, default and label (default: the name, with
    spaces) for decode errors."""
    return dataclasses.field(default=default, metadata={'wire': wire_type, 'label': label})


@dataclass_transform(frozen_default=True, field_specifiers=(wire,))
class Layout:
    """Base of a message: subclasses are frozen dataclasses whose fields are the table."""

    FIELDS: ClassVar[tuple[Field, ...]] = ()
    _CHECKS: ClassVar[tuple[tuple[str, Callable[[Any, str], Any]], ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        dataclasses.dataclass(frozen=True)(cls)
        rows = []
        for item in dataclasses.fields(cls):
            if 'wire' not in item.metadata:
                raise TypeError(f'{cls.__name__}.{item.name} is not declared with wire()')
            label = item.metadata['label'] or item.name.replace('_', ' ')
            rows.append(Field(item.name, item.metadata['wire'], label))
        cls.FIELDS = tuple(rows)
        cls._CHECKS = tuple((row.name, row.wire.check) for row in rows)

    def __post_init__(self) -> None:
        values = self.__dict__
        for name, check in self._CHECKS:
            values[name] = check(values[name], name)
        self.check()

    def check(self) -> None:
        """Rules across fields, after each field's own check (EncodeRangeError)."""


class WordMessage(Layout):
    """A message in 1553B data words; `NAME` ('joint command') names it in errors."""

    NAME: ClassVar[str] = ''
    WORDS: ClassVar[int] = 0
    _ENCODE: ClassVar[tuple] = ()
    _DECODE: ClassVar[tuple] = ()

    def __init_subclass__(cls, *, name: str = '', **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.NAME = name or cls.NAME
        for field in cls.FIELDS:
            if not field.wire.words:
                raise TypeError(f'{cls.__name__}.{field.name} is not carried in data words')
        cls.WORDS = sum(field.wire.words for field in cls.FIELDS)
        cls._ENCODE = tuple((field.name, field.wire.to_words) for field in cls.FIELDS)
        ends = list(itertools.accumulate(field.wire.words for field in cls.FIELDS))
        cls._DECODE = tuple(
            (slice(end - field.wire.words, end), field.wire.from_words, field.label)
            for field, end in zip(cls.FIELDS, ends, strict=True)
        )

    def to_words(self) -> list[int]:
        """The data words, fields in table order."""
        words: list[int] = []
        values = self.__dict__
        for name, encode in self._ENCODE:
            words.extend(encode(values[name]))
        return words

    @classmethod
    def from_words(cls, words: Sequence[int]) -> WordMessage:
        """Message from exactly WORDS data words (WordCountMismatch, WordFormatError)."""
        words = tuple(words)
        if len(words) != cls.WORDS:
            raise WordCountMismatch(cls.WORDS, len(words), cls.NAME)
        for word in words:
            if isinstance(word, bool) or not isinstance(word, int) or not 0 <= word <= 0xFFFF:
                raise WordFormatError(word, f'{cls.NAME}: data word value must be 0..0xFFFF')
        return cls._from_checked_words(words)

    @classmethod
    def _from_checked_words(cls, words: Sequence[int]) -> WordMessage:
        name = cls.NAME
        return cls(*[decode(words[part], name, label) for part, decode, label in cls._DECODE])


class BytePayload(Layout):
    """A payload in bytes: the fixed fields as one little-endian struct, then an optional tail.
    `NAME` ('START') names it in errors."""

    NAME: ClassVar[str] = ''
    HEAD: ClassVar[struct.Struct] = struct.Struct('<')
    """The fixed part (every field but a tail)."""
    _PACK: ClassVar[tuple] = ()
    _UNPACK: ClassVar[tuple] = ()

    def __init_subclass__(cls, *, name: str = '', **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.NAME = name or cls.NAME
        for field in cls._head():
            if not field.wire.codes:
                raise TypeError(f'{cls.__name__}.{field.name} is not carried in a payload head')
        head = cls._head()
        cls.HEAD = struct.Struct('<' + ''.join(field.wire.codes for field in head))
        cls._PACK = tuple((field.name, field.wire.to_struct) for field in head)
        ends = list(itertools.accumulate(field.wire.items for field in head))
        cls._UNPACK = tuple(
            (slice(end - field.wire.items, end), field.wire.from_struct)
            for field, end in zip(head, ends, strict=True)
        )

    @classmethod
    def _head(cls) -> tuple[Field, ...]:
        return cls.FIELDS[:-1] if cls._tail() else cls.FIELDS

    @classmethod
    def _tail(cls) -> Field | None:
        last = cls.FIELDS[-1] if cls.FIELDS else None
        return last if last is not None and isinstance(last.wire, Tail) else None

    def to_bytes(self) -> bytes:
        """Payload bytes: the fixed fields packed in table order, then the tail."""
        items: list[Any] = []
        values = self.__dict__
        for name, to_struct in self._PACK:
            items.extend(to_struct(values[name]))
        data = self.HEAD.pack(*items)
        tail = self._tail()
        return data if tail is None else data + tail.wire.pack(getattr(self, tail.name))

    @classmethod
    def from_bytes(cls, data: bytes) -> BytePayload:
        """Decode; LengthError on a bad length, PayloadError for a value a field refuses."""
        data = bytes(data)
        tail, size = cls._tail(), cls.HEAD.size
        if tail is None and len(data) != size:
            raise LengthError(len(data), f'{size}', f'{cls.NAME} payload')
        if tail is not None and len(data) < size:
            raise LengthError(len(data), f'>= {size}', f'{cls.NAME} payload')
        items = cls.HEAD.unpack_from(data)
        values = [from_struct(items[part]) for part, from_struct in cls._UNPACK]
        if tail is not None:
            values.append(tail.wire.unpack(data, size, cls.NAME, tail.name))
        try:
            return cls(*values)
        except EncodeRangeError as error:
            raise PayloadError(cls.NAME, error.name, error.value, str(error)) from None
