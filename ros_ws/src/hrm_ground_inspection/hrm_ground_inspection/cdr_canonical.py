"""Canonical CDR bytes of the recorded link types: alignment padding set to zero.

The middleware leaves the alignment padding of a serialized message (after a string, before an
8-byte aligned sequence) uninitialized, so two runs that publish the same message record
different bytes. The recorder stores the bytes with every padding byte zeroed, so a bag is the
same bag whenever the messages are the same. Pure Python; little-endian CDR (XCDR1, the
4-byte encapsulation header first, alignment relative to the end of that header).
"""

from __future__ import annotations

from collections.abc import Callable

_HEADER = 4


class _Canonicalizer:
    """Walks a serialized message, zeroing the padding it skips."""

    def __init__(self, raw: bytes) -> None:
        self.data = bytearray(raw)
        self.offset = _HEADER

    def align(self, size: int) -> None:
        pad = -(self.offset - _HEADER) % size
        end = self.offset + pad
        if end > len(self.data):
            raise ValueError('truncated')
        self.data[self.offset : end] = bytes(pad)
        self.offset = end

    def u32(self) -> int:
        self.align(4)
        if self.offset + 4 > len(self.data):
            raise ValueError('truncated')
        value = int.from_bytes(self.data[self.offset : self.offset + 4], 'little')
        self.offset += 4
        return value

    def skip(self, count: int) -> None:
        if self.offset + count > len(self.data):
            raise ValueError('truncated')
        self.offset += count

    def string(self) -> None:
        self.skip(self.u32())

    def sequence(self, element_size: int) -> None:
        count = self.u32()
        if count:
            self.align(element_size)
        self.skip(count * element_size)

    def layout(self) -> None:  # std_msgs/MultiArrayLayout
        for _ in range(self.u32()):
            self.string()
            self.u32()
            self.u32()
        self.u32()  # data_offset

    def finish(self) -> bytes:
        self.data[self.offset :] = bytes(len(self.data) - self.offset)  # trailing padding
        return bytes(self.data)


def _multi_array(element_size: int) -> Callable[[_Canonicalizer], None]:
    def walk(c: _Canonicalizer) -> None:
        c.layout()
        c.sequence(element_size)

    return walk


def _joint_state(c: _Canonicalizer) -> None:
    c.u32()  # stamp.sec
    c.u32()  # stamp.nanosec
    c.string()  # frame_id
    for _ in range(c.u32()):  # name
        c.string()
    for _ in range(3):  # position, velocity, effort
        c.sequence(8)


_WALKERS: dict[str, Callable[[_Canonicalizer], None]] = {
    'std_msgs/msg/UInt32MultiArray': _multi_array(4),
    'std_msgs/msg/UInt8MultiArray': _multi_array(1),
    'sensor_msgs/msg/JointState': _joint_state,
}


def canonical_cdr(type_name: str, raw: bytes) -> bytes:
    """`raw` with its padding zeroed; unchanged for other types or bytes that do not parse."""
    walker = _WALKERS.get(type_name)
    if walker is None or raw[:2] != b'\x00\x01':
        return raw
    canonicalizer = _Canonicalizer(raw)
    try:
        walker(canonicalizer)
    except ValueError:
        return raw
    return canonicalizer.finish()
