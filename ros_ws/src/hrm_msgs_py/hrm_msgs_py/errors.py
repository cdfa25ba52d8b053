"""Exceptions of the rig: bad input from a link, and misuse (a bad value, a bad configuration).

Two flat families, in the manner of python-can's `can/exceptions.py`::

    Exception
     +-- LinkError               bad input from a link: count it, NAK it, go on
     |    +-- ParityError        a wire word with even parity
     |    +-- WordFormatError    bits out of range, invalid sync, reserved bits
     |    +-- SyncError          data sync where a command/status sync belongs, or back
     |    +-- WordCountMismatch  more or fewer data words than the command says
     |    +-- AddressMismatch    a status word from another RT
     |    +-- SegmentOrderError  segments that do not form a transfer
     |    +-- LengthError        a datagram, payload or segment of the wrong length
     |    +-- CrcError           a datagram whose CRC-32 does not match
     |    +-- HeaderError        a datagram header with a wrong magic, version or flags
     |    +-- UnknownTypeError   a datagram type the protocol does not define
     |    +-- TagError           an operator command with a missing or wrong HMAC tag
     |    +-- ReplayError        a sequence number already accepted
     |    +-- PayloadError       a payload whose content is invalid (bad enum, NaN...)
     +-- ValueError
          +-- UsageError         misuse: a programming or set-up error, never link input
               +-- EncodeRangeError   a value a codec or field cannot represent
               +-- ConfigError        a node parameter or config field with an invalid value
               +-- KeyFileError       an operator key file that cannot be used
               +-- UnknownTopicError  a topic name topics.py does not define

A receiver catches LinkError where bytes from a link are decoded; a UsageError goes up to the
node's start-up (hrm_msgs_py.node_main.run_node prints it) or fails a test. Every exception
keeps the offending data as attributes so a monitor line, a NAK or a start-up message can name
exactly what was wrong.
"""

from __future__ import annotations


class LinkError(Exception):
    """Bad input from a link (catch this where a receiver decodes what a link delivered)."""


class ParityError(LinkError):
    """A 1553B wire word whose parity bit does not give odd parity over its 16 data bits."""

    def __init__(self, raw: int, parity_bit: int, expected_parity_bit: int) -> None:
        self.raw = raw
        self.parity_bit = parity_bit
        self.expected_parity_bit = expected_parity_bit
        super().__init__(
            f'parity error in wire word 0x{raw:05X}: parity bit {parity_bit}, '
            f'odd parity needs {expected_parity_bit}'
        )


class WordFormatError(LinkError):
    """A word or field not valid on the link (bits out of range, invalid sync, reserved bits)."""

    def __init__(self, value: object, reason: str) -> None:
        self.value = value
        self.reason = reason
        shown = f'0x{value:X}' if isinstance(value, int) else repr(value)
        super().__init__(f'bad word {shown}: {reason}')


class SyncError(LinkError):
    """A word with the wrong sync type for its place in a segment (data sync vs command sync)."""

    def __init__(self, word_index: int, expected: str, found: str, context: str) -> None:
        self.word_index = word_index
        self.expected = expected
        self.found = found
        self.context = context
        super().__init__(
            f'sync error in {context}: word {word_index} has {found} sync, expected {expected}'
        )


class WordCountMismatch(LinkError):  # noqa: N818 (name fixed by the protocol spec)
    """A segment or payload carrying a different number of data words than its command says."""

    def __init__(self, expected: int, actual: int, context: str) -> None:
        self.expected = expected
        self.actual = actual
        self.context = context
        super().__init__(f'word count mismatch in {context}: expected {expected}, got {actual}')


class AddressMismatch(LinkError):  # noqa: N818 (pairs with WordCountMismatch)
    """A status word from another RT than the one commanded, or an inconsistent RT-RT pair."""

    def __init__(self, expected: int, actual: int, context: str) -> None:
        self.expected = expected
        self.actual = actual
        self.context = context
        super().__init__(f'address mismatch in {context}: expected RT {expected}, got RT {actual}')


class SegmentOrderError(LinkError):
    """Bus segments that do not form a transfer (wrong source order, missing or extra segments)."""

    def __init__(self, sources: tuple[str, ...], expected: tuple[str, ...], reason: str) -> None:
        self.sources = sources
        self.expected = expected
        self.reason = reason
        super().__init__(
            f'segment order error: got sources {list(sources)}, expected {list(expected)}: '
            f'{reason}'
        )


class LengthError(LinkError):
    """A datagram, payload or segment whose length is out of bounds or disagrees with a field."""

    def __init__(self, length: int, expected: str, context: str) -> None:
        self.length = length
        self.expected = expected
        self.context = context
        super().__init__(f'length error in {context}: {length} bytes/words, expected {expected}')


class CrcError(LinkError):
    """A datagram whose CRC-32 does not match its contents."""

    def __init__(self, received_crc: int, computed_crc: int, length: int) -> None:
        self.received_crc = received_crc
        self.computed_crc = computed_crc
        self.length = length
        super().__init__(
            f'CRC error in {length}-byte datagram: received 0x{received_crc:08X}, '
            f'computed 0x{computed_crc:08X}'
        )


class HeaderError(LinkError):
    """A datagram header with a wrong magic, an unsupported version or undefined flag bits."""

    def __init__(self, field: str, value: object, expected: object) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f'bad datagram header field {field}: {value!r}, expected {expected!r}')


class UnknownTypeError(LinkError):
    """A datagram type code (or payload class) that the protocol does not define."""

    def __init__(self, type_code: object, known: tuple[str, ...]) -> None:
        self.type_code = type_code
        self.known = known
        super().__init__(f'unknown message type {type_code!r}; known types: {", ".join(known)}')


class TagError(LinkError):
    """An operator command whose HMAC-SHA256 tag is missing, unexpected or wrong."""

    def __init__(self, sequence: int, type_name: str, reason: str) -> None:
        self.sequence = sequence
        self.type_name = type_name
        self.reason = reason
        super().__init__(f'tag error on {type_name} datagram seq {sequence}: {reason}')


class ReplayError(LinkError):
    """A datagram whose sequence number this receiver has already accepted (or is too old)."""

    def __init__(self, sender_id: int, sequence: int, highest_sequence: int, reason: str) -> None:
        self.sender_id = sender_id
        self.sequence = sequence
        self.highest_sequence = highest_sequence
        self.reason = reason
        super().__init__(
            f'replay refused from sender 0x{sender_id:08X}: seq {sequence} '
            f'(highest accepted {highest_sequence}): {reason}'
        )


class PayloadError(LinkError):
    """A payload of the right length whose content is invalid (bad enum, bad UTF-8, NaN...)."""

    def __init__(self, type_name: str, field: str, value: object, reason: str) -> None:
        self.type_name = type_name
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f'bad {type_name} payload field {field}={value!r}: {reason}')


class UsageError(ValueError):
    """Misuse: a value the code cannot take or a configuration that cannot work."""


class EncodeRangeError(UsageError):
    """A value a codec or field cannot represent (out of range, NaN, infinite, wrong type)."""

    def __init__(self, name: str, value: object, minimum: object, maximum: object) -> None:
        self.name = name
        self.value = value
        self.minimum = minimum
        self.maximum = maximum
        super().__init__(f'{name}={value!r} cannot be encoded: valid range [{minimum}, {maximum}]')


class KeyFileError(UsageError):
    """An operator key file that is missing, unreadable, malformed or readable by group/others."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f'operator key file {path}: {reason}')


class UnknownTopicError(UsageError):
    """A topic name that topics.py does not define."""

    def __init__(self, name: str, known: tuple[str, ...]) -> None:
        self.name = name
        self.known = known
        super().__init__(f'unknown topic {name!r}; known: {", ".join(known)}')


class ConfigError(UsageError):
    """A node parameter or config field with an invalid value (stops the node with this message).

    The one ConfigError of every package of the rig: `parameter` names the parameter (or the
    config field), `value` is what was given, `expected` says what is valid.
    """

    def __init__(self, parameter: str, value: object, expected: str) -> None:
        self.parameter = parameter
        self.value = value
        self.expected = expected
        super().__init__(f'parameter {parameter}={value!r} is invalid: expected {expected}')
