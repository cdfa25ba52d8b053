"""UDP link framing: datagram header, payload, HMAC-SHA256 tag for operator commands, CRC-32.

Datagram layout (little-endian), at most 1472 bytes (one Ethernet MTU of UDP payload):

    offset  size  field
    0       4     magic b'HRMG'
    4       1     version (1)
    5       1     type (protocol.udp.MessageType)
    6       1     flags (bit 0: HMAC tag present; other bits zero)
    7       4     sender id (u32, chosen at random per sender session; scopes the sequence)
    11      4     sequence (u32, increasing per sender)
    15      8     sim timestamp (u64 ns)
    23      2     payload length (u16)
    25      n     payload (protocol.udp payload bytes)
    25+n    32    HMAC-SHA256 over header + payload (operator commands only)
    ...     4     CRC-32 (zlib.crc32) over everything before it

The sender id is an addition to the minimum header: a console restarts its sequence at 1 on
every run, so a receiver's replay window is kept per (authenticated) sender id.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from hrm_msgs_py.errors import (
    CrcError,
    EncodeRangeError,
    HeaderError,
    KeyFileError,
    LengthError,
    PayloadError,
    ReplayError,
    TagError,
    UnknownTypeError,
)
from hrm_msgs_py.protocol.fields import U32, U64
from hrm_msgs_py.protocol.udp import (
    OPERATOR_COMMAND_TYPES,
    PAYLOAD_CLASSES,
    MessageType,
    Payload,
    TaskChunk,
    decode_payload,
)

MAGIC = b'HRMG'
VERSION = 1
FLAG_HMAC = 0x01
HEADER = struct.Struct('<4sBBBIIQH')
HEADER_BYTES = HEADER.size
TAG_BYTES = 32
CRC_BYTES = 4
MAX_DATAGRAM_BYTES = 1472
MAX_PAYLOAD_BYTES = MAX_DATAGRAM_BYTES - HEADER_BYTES - TAG_BYTES - CRC_BYTES
"""Largest payload of any type (the tagged case bounds it), 1411 bytes."""
TASK_CHUNK_MAX_DATA_BYTES = MAX_PAYLOAD_BYTES - TaskChunk.HEAD.size
"""Largest scenario text slice per TASK_CHUNK, 1403 bytes."""
MIN_KEY_BYTES = 16


@dataclass(frozen=True)
class Datagram:
    """A decoded datagram: header fields, the payload dataclass, whether its tag was verified."""

    message_type: MessageType
    sender_id: int
    sequence: int
    stamp_ns: int
    payload: Payload
    tag_verified: bool


def encode_datagram(
    payload: Payload, *, sender_id: int, sequence: int, stamp_ns: int, key: bytes | None = None
) -> bytes:
    """Frame a payload. Operator commands need `key` (TagError without); others ignore it."""
    message_type = type(payload).TYPE
    U32.check(sender_id, 'sender_id')
    U32.check(sequence, 'sequence')
    U64.check(stamp_ns, 'stamp_ns')
    body = payload.to_bytes()
    if len(body) > MAX_PAYLOAD_BYTES:
        raise LengthError(len(body), f'<= {MAX_PAYLOAD_BYTES}', f'{message_type.name} payload')
    tagged = message_type in OPERATOR_COMMAND_TYPES
    if tagged and not key:
        raise TagError(sequence, message_type.name, 'operator command needs the operator key')
    head = HEADER.pack(
        MAGIC,
        VERSION,
        int(message_type),
        FLAG_HMAC if tagged else 0,
        sender_id,
        sequence,
        stamp_ns,
        len(body),
    )
    framed = head + body
    if tagged:
        framed += hmac.new(key, framed, hashlib.sha256).digest()
    return framed + struct.pack('<I', zlib.crc32(framed))


def decode_datagram(data: bytes, key: bytes | None = None, verify_tag: bool = True) -> Datagram:
    """Check and decode a datagram.

    Raises LengthError, CrcError, HeaderError, UnknownTypeError, TagError (operator command with
    a missing or wrong tag, or no key to check it; a tag on another type), PayloadError. With
    `verify_tag` False (a recorder or monitor without the key) the tag is not checked and
    `tag_verified` is False; never act on such an operator command.
    """
    data = bytes(data)
    if not HEADER_BYTES + CRC_BYTES <= len(data) <= MAX_DATAGRAM_BYTES:
        raise LengthError(
            len(data), f'{HEADER_BYTES + CRC_BYTES}..{MAX_DATAGRAM_BYTES}', 'datagram'
        )
    (received_crc,) = struct.unpack_from('<I', data, len(data) - CRC_BYTES)
    computed_crc = zlib.crc32(data[:-CRC_BYTES])
    if received_crc != computed_crc:
        raise CrcError(received_crc, computed_crc, len(data))
    magic, version, type_code, flags, sender_id, sequence, stamp_ns, length = HEADER.unpack_from(
        data
    )
    if magic != MAGIC:
        raise HeaderError('magic', magic, MAGIC)
    if version != VERSION:
        raise HeaderError('version', version, VERSION)
    if flags & ~FLAG_HMAC:
        raise HeaderError('flags', flags, f'only bit 0 (0x{FLAG_HMAC:02X})')
    tagged = bool(flags & FLAG_HMAC)
    expected_length = HEADER_BYTES + length + (TAG_BYTES if tagged else 0) + CRC_BYTES
    if len(data) != expected_length:
        raise LengthError(
            len(data), f'{expected_length} (payload length field {length})', 'datagram'
        )
    try:
        message_type = MessageType(type_code)
    except ValueError:
        raise UnknownTypeError(type_code, tuple(t.name for t in PAYLOAD_CLASSES)) from None
    needs_tag = message_type in OPERATOR_COMMAND_TYPES
    if needs_tag and not tagged:
        raise TagError(sequence, message_type.name, 'operator command without HMAC tag')
    if tagged and not needs_tag:
        raise TagError(sequence, message_type.name, 'HMAC tag on a non-command datagram')
    body_end = HEADER_BYTES + length
    verified = False
    if tagged and verify_tag:
        if not key:
            raise TagError(sequence, message_type.name, 'no operator key to verify the tag')
        expected_tag = hmac.new(key, data[:body_end], hashlib.sha256).digest()
        if not hmac.compare_digest(expected_tag, data[body_end : body_end + TAG_BYTES]):
            raise TagError(sequence, message_type.name, 'HMAC tag does not match (wrong key?)')
        verified = True
    payload = decode_payload(message_type, data[HEADER_BYTES:body_end])
    return Datagram(message_type, sender_id, sequence, stamp_ns, payload, verified)


@dataclass
class DatagramWriter:
    """Frames datagrams for one sender session: random sender id, sequence 1, 2, 3, ..."""

    key: bytes | None = None
    sender_id: int = field(default_factory=lambda: secrets.randbits(32))
    next_sequence: int = 1

    def encode(self, payload: Payload, stamp_ns: int) -> bytes:
        """Frame `payload` with the next sequence number (see `last_sequence`)."""
        framed = encode_datagram(
            payload,
            sender_id=self.sender_id,
            sequence=self.next_sequence,
            stamp_ns=stamp_ns,
            key=self.key,
        )
        self.next_sequence += 1
        return framed

    @property
    def last_sequence(self) -> int:
        """Sequence number of the datagram last encoded (to match its ACK/NAK)."""
        return self.next_sequence - 1


def session_sender_id(name: str, start_ns: int) -> int:
    """A sender id that is the same in every run of a scenario and new for every session: the
    sender's name and the simulated instant it joined (lockstep; a restarted sender joins
    later, so its sequence restarting at 1 is no replay)."""
    return zlib.crc32(f'{name}@{start_ns}'.encode())


class ReplayGuard:
    """Refuses replayed datagrams: a sliding window of accepted sequences per sender id.

    A sequence above the highest one seen is accepted; one within `window` below it is
    accepted once; an older one is refused. Call `accept` only for a datagram whose tag checked.
    """

    def __init__(self, window: int = 64) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise EncodeRangeError('window', window, 1, 'inf')
        self.window = window
        self._highest: dict[int, int] = {}
        self._seen: dict[int, int] = {}

    def check(self, sender_id: int, sequence: int) -> None:
        """Raise ReplayError if `sequence` from `sender_id` would be a replay (records nothing)."""
        highest = self._highest.get(sender_id)
        if highest is None or sequence > highest:
            return
        if highest - sequence >= self.window:
            raise ReplayError(
                sender_id, sequence, highest, f'older than the {self.window}-datagram window'
            )
        if self._seen[sender_id] >> (highest - sequence) & 1:
            raise ReplayError(sender_id, sequence, highest, 'sequence already accepted')

    def accept(self, sender_id: int, sequence: int) -> None:
        """Check and record `sequence`; raises ReplayError for a replay."""
        self.check(sender_id, sequence)
        highest = self._highest.get(sender_id)
        mask = (1 << self.window) - 1
        if highest is None:
            self._highest[sender_id], self._seen[sender_id] = sequence, 1
        elif sequence > highest:
            self._seen[sender_id] = ((self._seen[sender_id] << (sequence - highest)) | 1) & mask
            self._highest[sender_id] = sequence
        else:
            self._seen[sender_id] |= 1 << (highest - sequence)


DEFAULT_KEY_FILE = '~/.config/hrm_ground_test/operator.key'
"""The operator key `make setup` writes, used when no option and no $HRM_KEY_FILE name one."""


def load_key(path: str | os.PathLike[str]) -> bytes:
    """Read a hex operator key; refuses a file group/others can read or write, or a short key."""
    path = Path(path)
    try:
        info = path.stat()
    except OSError as error:
        raise KeyFileError(str(path), f'cannot stat: {error.strerror}') from None
    if not stat.S_ISREG(info.st_mode):
        raise KeyFileError(str(path), 'not a regular file')
    mode = stat.S_IMODE(info.st_mode)
    if mode & 0o077:
        raise KeyFileError(
            str(path), f'mode {mode:04o} lets group/others access it; run: chmod 600 {path}'
        )
    try:
        text = path.read_text(encoding='ascii').strip()
        key = bytes.fromhex(text)
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise KeyFileError(str(path), f'not a hex key: {error}') from None
    if len(key) < MIN_KEY_BYTES:
        raise KeyFileError(str(path), f'key has {len(key)} bytes, at least {MIN_KEY_BYTES} needed')
    return key


def split_task_text(
    task_id: int, text: str, max_chunk_bytes: int = TASK_CHUNK_MAX_DATA_BYTES
) -> list[TaskChunk]:
    """Cut a scenario YAML text into TASK_CHUNK payloads (UTF-8 bytes, at most 65535 chunks)."""
    if not 1 <= max_chunk_bytes <= TASK_CHUNK_MAX_DATA_BYTES:
        raise EncodeRangeError('max_chunk_bytes', max_chunk_bytes, 1, TASK_CHUNK_MAX_DATA_BYTES)
    raw = text.encode('utf-8')
    pieces = [raw[i : i + max_chunk_bytes] for i in range(0, len(raw), max_chunk_bytes)] or [b'']
    if len(pieces) > 0xFFFF:
        raise EncodeRangeError('chunk count', len(pieces), 1, 0xFFFF)
    return [TaskChunk(task_id, index, len(pieces), piece) for index, piece in enumerate(pieces)]


class TaskAssembler:
    """Collects TASK_CHUNKs (any order, duplicates allowed) until a task's text is complete."""

    def __init__(self) -> None:
        self._chunks: dict[int, dict[int, bytes]] = {}
        self._counts: dict[int, int] = {}

    def add(self, chunk: TaskChunk) -> str | None:
        """Store a chunk; returns the whole text once every chunk of its task has arrived.

        PayloadError when chunks of one task disagree on the count or on a chunk's bytes, or
        when the joined text is not UTF-8 (the task is then dropped).
        """
        count = self._counts.setdefault(chunk.task_id, chunk.count)
        if chunk.count != count:
            raise PayloadError(
                'TASK_CHUNK',
                'count',
                chunk.count,
                f'task {chunk.task_id} started with count {count}',
            )
        parts = self._chunks.setdefault(chunk.task_id, {})
        if parts.get(chunk.index, chunk.data) != chunk.data:
            raise PayloadError(
                'TASK_CHUNK',
                'data',
                chunk.index,
                f'chunk {chunk.index} of task {chunk.task_id} changed',
            )
        parts[chunk.index] = chunk.data
        if len(parts) < count:
            return None
        del self._chunks[chunk.task_id], self._counts[chunk.task_id]
        raw = b''.join(parts[index] for index in range(count))
        try:
            return raw.decode('utf-8')
        except UnicodeDecodeError as error:
            raise PayloadError(
                'TASK_CHUNK', 'data', chunk.task_id, f'joined text not UTF-8: {error}'
            ) from None
