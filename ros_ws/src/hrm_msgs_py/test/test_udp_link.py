"""Tests of udp_link: datagram framing, CRC, HMAC tag, replay guard, key file, task chunks."""

import os
import struct
import zlib

import pytest
from hrm_msgs_py_strategies import payloads
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_msgs_py.errors import (
    CrcError,
    HeaderError,
    KeyFileError,
    LengthError,
    PayloadError,
    ReplayError,
    TagError,
    UnknownTypeError,
)
from hrm_msgs_py.protocol import udp
from hrm_msgs_py.udp_link import (
    HEADER_BYTES,
    MAX_DATAGRAM_BYTES,
    TASK_CHUNK_MAX_DATA_BYTES,
    DatagramWriter,
    ReplayGuard,
    TaskAssembler,
    decode_datagram,
    encode_datagram,
    load_key,
    split_task_text,
)

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))


def _frame(payload, sequence=7, stamp_ns=123_456_789, sender_id=0xA5A5A5A5, key=KEY):
    return encode_datagram(
        payload, sender_id=sender_id, sequence=sequence, stamp_ns=stamp_ns, key=key
    )


def _recrc(body: bytes) -> bytes:
    """Replace the CRC so a deliberately edited datagram reaches the later checks."""
    return body + struct.pack('<I', zlib.crc32(body))


@given(payloads, st.integers(0, 2**32 - 1), st.integers(0, 2**64 - 1))
def test_datagram_round_trip(payload, sequence, stamp_ns):
    """decode(encode(p)) gives back the payload and every header field; tags verify."""
    datagram = decode_datagram(_frame(payload, sequence, stamp_ns), KEY)
    assert datagram.payload == payload
    assert (datagram.sequence, datagram.stamp_ns, datagram.sender_id) == (
        sequence,
        stamp_ns,
        0xA5A5A5A5,
    )
    assert datagram.message_type is payload.TYPE
    assert datagram.tag_verified == (payload.TYPE in udp.OPERATOR_COMMAND_TYPES)


def test_known_layout():
    """START 3 seq 1 ts 2 sender 4: 25-byte header 'HRMG',1,2,1(flag),4,1,2,4; 4-byte payload,
    32-byte tag, CRC-32 of the rest; ACK carries no tag (flags 0)."""
    raw = _frame(udp.Start(3), sequence=1, stamp_ns=2, sender_id=4)
    assert len(raw) == 25 + 4 + 32 + 4
    assert raw[:HEADER_BYTES] == b'HRMG\x01\x02\x01' + struct.pack('<IIQH', 4, 1, 2, 4)
    assert struct.unpack('<I', raw[-4:])[0] == zlib.crc32(raw[:-4])
    ack = _frame(udp.Ack(1, 2), key=None)
    assert ack[6] == 0 and len(ack) == 25 + 5 + 4


@settings(max_examples=30, deadline=None)
@given(payloads)
def test_every_single_bit_flip_is_caught(payload):
    """Flipping any one bit of a datagram makes decoding fail with CrcError."""
    raw = bytearray(_frame(payload))
    for index in range(len(raw) * 8):
        raw[index // 8] ^= 1 << (index % 8)
        with pytest.raises(CrcError):
            decode_datagram(bytes(raw), KEY)
        raw[index // 8] ^= 1 << (index % 8)


def test_wrong_key_missing_tag_and_no_key():
    """Wrong key, stripped tag, tag on a non-command and no key to check are TagErrors."""
    raw = _frame(udp.EStop())
    with pytest.raises(TagError, match='does not match'):
        decode_datagram(raw, OTHER_KEY)
    with pytest.raises(TagError, match='no operator key'):
        decode_datagram(raw, None)
    unverified = decode_datagram(raw, None, verify_tag=False)
    assert unverified.payload == udp.EStop() and not unverified.tag_verified
    head = bytearray(raw[:HEADER_BYTES])
    head[6] = 0
    with pytest.raises(TagError, match='without HMAC'):
        decode_datagram(_recrc(bytes(head)), KEY)
    with pytest.raises(TagError):
        encode_datagram(udp.Stop(1), sender_id=1, sequence=1, stamp_ns=0, key=None)
    ack = bytearray(_frame(udp.Ack(1, 1), key=None)[:-4])
    ack[6] = 1
    with pytest.raises(TagError, match='non-command'):
        decode_datagram(_recrc(bytes(ack) + bytes(32)), KEY)


def test_bad_header_length_and_type():
    """Bad magic/version/flags, short/long/inconsistent lengths and unknown types are refused."""
    body = _frame(udp.Ack(1, 1), key=None)[:-4]
    with pytest.raises(HeaderError):
        decode_datagram(_recrc(b'XXXX' + body[4:]))
    with pytest.raises(HeaderError):
        decode_datagram(_recrc(body[:4] + b'\x02' + body[5:]))
    with pytest.raises(HeaderError):
        decode_datagram(_recrc(body[:6] + b'\x04' + body[7:]))
    with pytest.raises(UnknownTypeError):
        decode_datagram(_recrc(body[:5] + b'\x63' + body[6:]))
    with pytest.raises(LengthError):
        decode_datagram(_recrc(body + b'\x00'))
    with pytest.raises(LengthError):
        decode_datagram(b'\x00' * 10)
    with pytest.raises(LengthError):
        decode_datagram(b'\x00' * (MAX_DATAGRAM_BYTES + 1))
    with pytest.raises(LengthError):
        encode_datagram(udp.Nak(1, 1, 'x' * 1500), sender_id=1, sequence=1, stamp_ns=0)
    with pytest.raises(PayloadError):
        nak = _frame(udp.Nak(1, 1, 'ab'), key=None)[:-4]
        decode_datagram(_recrc(nak[:-2] + b'\xff\xfe'))


def test_replay_guard_window():
    """Fresh and out-of-order-but-new sequences pass once; replays and too-old ones are refused."""
    guard = ReplayGuard(window=4)
    for sequence in (1, 3, 2, 10):
        guard.accept(0xA, sequence)
    with pytest.raises(ReplayError, match='already accepted'):
        guard.accept(0xA, 10)
    with pytest.raises(ReplayError, match='window'):
        guard.accept(0xA, 3)
    guard.accept(0xA, 8)
    with pytest.raises(ReplayError):
        guard.accept(0xA, 8)
    guard.accept(0xB, 1)
    guard.check(0xB, 2)
    guard.accept(0xB, 2)


@given(st.lists(st.integers(0, 200), min_size=1, max_size=60))
def test_replay_guard_accepts_each_sequence_at_most_once(sequences):
    """Whatever the order, no (sender, sequence) is ever accepted twice."""
    guard = ReplayGuard(window=16)
    accepted = []
    for sequence in sequences:
        try:
            guard.accept(1, sequence)
        except ReplayError:
            continue
        accepted.append(sequence)
    assert len(accepted) == len(set(accepted))
    assert accepted[0] == sequences[0]


def test_writer_and_guard_together():
    """A writer numbers datagrams 1, 2, ...; a replay of the first is refused by the guard."""
    writer = DatagramWriter(key=KEY, sender_id=9)
    first = writer.encode(udp.Start(1), 0)
    second = writer.encode(udp.Pause(1), 5)
    assert writer.last_sequence == 2
    guard = ReplayGuard()
    for raw in (first, second):
        datagram = decode_datagram(raw, KEY)
        guard.accept(datagram.sender_id, datagram.sequence)
    replayed = decode_datagram(first, KEY)
    with pytest.raises(ReplayError):
        guard.accept(replayed.sender_id, replayed.sequence)


def test_load_key(tmp_path):
    """A 0600 hex file loads; 0644, missing, non-hex and short keys are refused clearly."""
    path = tmp_path / 'operator.key'
    path.write_text(KEY.hex() + '\n')
    os.chmod(path, 0o600)
    assert load_key(path) == KEY
    os.chmod(path, 0o644)
    with pytest.raises(KeyFileError, match='0644'):
        load_key(path)
    with pytest.raises(KeyFileError, match='cannot stat'):
        load_key(tmp_path / 'missing.key')
    path.write_text('zz')
    os.chmod(path, 0o600)
    with pytest.raises(KeyFileError, match='not a hex key'):
        load_key(path)
    path.write_text('abcd')
    with pytest.raises(KeyFileError, match='at least'):
        load_key(path)


@given(st.text(max_size=5000), st.integers(1, 700))
def test_task_text_split_and_reassembled(text, chunk_bytes):
    """split_task_text + TaskAssembler (in reverse order, with a duplicate) restore the text."""
    chunks = split_task_text(42, text, chunk_bytes)
    assert all(len(c.data) <= chunk_bytes for c in chunks)
    assembler = TaskAssembler()
    duplicate = [chunks[-1]] if len(chunks) > 1 else []
    results = [assembler.add(chunk) for chunk in [*duplicate, *reversed(chunks)]]
    assert results[-1] == text
    assert all(r is None for r in results[:-1])


def test_task_chunks_fit_a_datagram():
    """A full-size TASK_CHUNK frames into exactly the 1472-byte maximum."""
    chunk = udp.TaskChunk(1, 0, 1, b'x' * TASK_CHUNK_MAX_DATA_BYTES)
    assert len(_frame(chunk)) == MAX_DATAGRAM_BYTES


def test_task_assembler_inconsistent_chunks():
    """Chunks of one task with another count or changed bytes are PayloadErrors."""
    assembler = TaskAssembler()
    assembler.add(udp.TaskChunk(1, 0, 2, b'a'))
    with pytest.raises(PayloadError):
        assembler.add(udp.TaskChunk(1, 1, 3, b'b'))
    with pytest.raises(PayloadError):
        assembler.add(udp.TaskChunk(1, 0, 2, b'c'))
