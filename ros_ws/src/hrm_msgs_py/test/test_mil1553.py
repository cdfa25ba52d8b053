"""Tests of mil1553: wire words, command/status words, message formats, parsing, timing."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_msgs_py.errors import (
    AddressMismatch,
    EncodeRangeError,
    LengthError,
    LinkError,
    ParityError,
    SegmentOrderError,
    SyncError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.mil1553 import (
    BusSegment,
    BusTiming,
    CommandWord,
    ModeCode,
    StatusWord,
    SyncType,
    Transfer,
    TransferFormat,
    bc_segment,
    data_word,
    decode_bc_segment,
    decode_rt_segment,
    decode_wire_word,
    encode_wire_word,
    frame_load,
    mode_code_has_data,
    mode_code_spec,
    parse_transfer,
    rt_segment,
    transfer_segments,
    transfer_time_us,
)

rt_addresses = st.integers(0, 30)
data_subaddresses = st.integers(1, 30)
word_counts = st.integers(1, 32)
words16 = st.integers(0, 0xFFFF)


@st.composite
def status_words(draw, rt_address=None):
    """Status words with random flags (address drawn unless given)."""
    address = draw(rt_addresses) if rt_address is None else rt_address
    flags = draw(st.lists(st.booleans(), min_size=8, max_size=8))
    return StatusWord(address, *flags)


@st.composite
def command_words(draw):
    """Any legal command word: data transfers and mode commands, broadcast or not."""
    address = draw(st.integers(0, 31))
    if draw(st.booleans()):
        return CommandWord.data_transfer(
            address, draw(st.booleans()), draw(data_subaddresses), draw(word_counts)
        )
    code = draw(st.integers(0, 31))
    return CommandWord.mode(address, code, subaddress=draw(st.sampled_from((0, 31))))


def _mode_legal(code, transmit, broadcast):
    """The standard's T/R and broadcast rules for a mode code."""
    spec = mode_code_spec(code)
    if spec is not None and spec.transmit != transmit:
        return False
    if broadcast and transmit and mode_code_has_data(code):
        return False
    return not (broadcast and spec is not None and not spec.broadcast_allowed)


@st.composite
def transfers(draw):
    """A complete transfer of any of the ten formats, with consistent statuses and data."""
    kind = draw(st.sampled_from(list(TransferFormat)))
    if kind in (
        TransferFormat.BC_TO_RT,
        TransferFormat.RT_TO_BC,
        TransferFormat.BROADCAST_BC_TO_RT,
    ):
        broadcast = kind is TransferFormat.BROADCAST_BC_TO_RT
        address = 31 if broadcast else draw(rt_addresses)
        count = draw(word_counts)
        command = CommandWord.data_transfer(
            address, kind is TransferFormat.RT_TO_BC, draw(data_subaddresses), count
        )
        statuses = () if broadcast else (draw(status_words(address)),)
        data = draw(st.lists(words16, min_size=count, max_size=count))
        if kind is TransferFormat.RT_TO_BC and statuses[0].suppresses_data and draw(st.booleans()):
            data = []
        return Transfer(command, tuple(data), statuses=statuses)
    if kind in (TransferFormat.RT_TO_RT, TransferFormat.BROADCAST_RT_TO_RT):
        tx_address = draw(rt_addresses)
        rx_address = (
            31
            if kind is TransferFormat.BROADCAST_RT_TO_RT
            else draw(rt_addresses.filter(lambda a: a != tx_address))
        )
        count = draw(word_counts)
        command = CommandWord.data_transfer(rx_address, False, draw(data_subaddresses), count)
        tx_command = CommandWord.data_transfer(tx_address, True, draw(data_subaddresses), count)
        tx_status = draw(status_words(tx_address))
        data = draw(st.lists(words16, min_size=count, max_size=count))
        if tx_status.suppresses_data and draw(st.booleans()):
            data = []
        statuses = (
            (tx_status,) if rx_address == 31 else (tx_status, draw(status_words(rx_address)))
        )
        return Transfer(command, tuple(data), tx_command, statuses)
    broadcast = kind in (TransferFormat.BROADCAST_MODE_NO_DATA, TransferFormat.BROADCAST_MODE_DATA)
    with_data = kind in (
        TransferFormat.MODE_DATA_TRANSMIT,
        TransferFormat.MODE_DATA_RECEIVE,
        TransferFormat.BROADCAST_MODE_DATA,
    )
    transmit_options = {
        TransferFormat.MODE_DATA_TRANSMIT: (True,),
        TransferFormat.MODE_DATA_RECEIVE: (False,),
        TransferFormat.BROADCAST_MODE_DATA: (False,),
    }.get(kind, (True, False))
    pairs = [
        (code, transmit)
        for code in range(32)
        for transmit in transmit_options
        if mode_code_has_data(code) == with_data and _mode_legal(code, transmit, broadcast)
    ]
    code, transmit = draw(st.sampled_from(pairs))
    address = 31 if broadcast else draw(rt_addresses)
    command = CommandWord.mode(address, code, transmit, draw(st.sampled_from((0, 31))))
    statuses = () if broadcast else (draw(status_words(address)),)
    data = tuple(draw(st.lists(words16, min_size=1, max_size=1))) if with_data else ()
    if (
        kind is TransferFormat.MODE_DATA_TRANSMIT
        and statuses[0].suppresses_data
        and draw(st.booleans())
    ):
        data = ()
    return Transfer(command, data, statuses=statuses)


@given(st.sampled_from(list(SyncType)), words16)
def test_wire_word_round_trip(sync, value):
    """decode_wire_word inverts encode_wire_word for both syncs and every 16-bit value."""
    assert decode_wire_word(encode_wire_word(sync, value)) == (sync, value)


@given(st.sampled_from(list(SyncType)), words16)
def test_every_single_bit_flip_of_a_wire_word_is_caught(sync, value):
    """Flipping any one of the 32 carrier bits is refused: bits 0-16 by parity, rest as format."""
    raw = encode_wire_word(sync, value)
    for bit in range(32):
        expected = ParityError if bit <= 16 else WordFormatError
        with pytest.raises(expected):
            decode_wire_word(raw ^ (1 << bit))


def test_wire_word_known_answers():
    """Data words by hand: 0x0000 has 0 ones -> parity 1, data sync bit 18: 0x50000; 0x0001 has
    1 one -> parity 0: 0x40001; command-sync 0x0003 (2 ones) -> parity 1, bit 17: 0x30003."""
    assert data_word(0x0000) == 0x50000
    assert data_word(0x0001) == 0x40001
    assert data_word(0xFFFF) == 0x5FFFF
    assert encode_wire_word(SyncType.COMMAND_STATUS, 0x0003) == 0x30003


def test_command_word_known_answers():
    """By hand, MSB first (address 15-11, T/R 10, SA 9-5, WC/MC 4-0):
    RT5 R SA1 WC5 = 00101 0 00001 00101 = 0x2825, 5 ones -> parity 0, wire 0x22825;
    RT31 T SA0 MC1 = 11111 1 00000 00001 = 0xFC01, 7 ones -> parity 0, wire 0x2FC01;
    RT12 T SA2 WC32 = 01100 1 00010 00000 (32 sent as 0) = 0x6440, 4 ones -> parity 1, 0x36440;
    RT3 R SA31 MC17 = 00011 0 11111 10001 = 0x1BF1, 9 ones -> parity 0, wire 0x21BF1."""
    vectors = [
        (CommandWord.data_transfer(5, False, 1, 5), 0x2825, 0x22825),
        (CommandWord.mode(31, ModeCode.SYNCHRONIZE), 0xFC01, 0x2FC01),
        (CommandWord.data_transfer(12, True, 2, 32), 0x6440, 0x36440),
        (CommandWord.mode(3, ModeCode.SYNCHRONIZE_WITH_DATA_WORD, subaddress=31), 0x1BF1, 0x21BF1),
    ]
    for command, bits, wire in vectors:
        assert command.to_bits() == bits
        assert command.to_wire() == wire
        assert CommandWord.from_bits(bits) == command


def test_status_word_known_answers():
    """By hand (address 15-11, ME 10, instr 9, SR 8, reserved 7-5, BCR 4, busy 3, SSF 2, DBCA 1,
    TF 0): RT5 ME+TF = 00101 1 0 0 000 0 0 0 0 1 = 0x2C01, 4 ones -> parity 1, wire 0x32C01;
    RT30 busy+SSF+DBCA = 11110 0 0 0 000 0 1 1 1 0 = 0xF00E, 7 ones -> parity 0, wire 0x2F00E;
    RT1 instr+SR+BCR = 00001 0 1 1 000 1 0 0 0 0 = 0x0B10, 4 ones -> parity 1, wire 0x30B10."""
    vectors = [
        (StatusWord(5, message_error=True, terminal_flag=True), 0x2C01, 0x32C01),
        (
            StatusWord(30, busy=True, subsystem_flag=True, dynamic_bus_control_acceptance=True),
            0xF00E,
            0x2F00E,
        ),
        (
            StatusWord(1, instrumentation=True, service_request=True, broadcast_received=True),
            0x0B10,
            0x30B10,
        ),
    ]
    for status, bits, wire in vectors:
        assert status.to_bits() == bits
        assert status.to_wire() == wire
        assert StatusWord.from_bits(bits) == status


@given(command_words())
def test_command_word_round_trip(command):
    """from_bits(to_bits(c)) == c for every legal command word."""
    assert CommandWord.from_bits(command.to_bits()) == command


@given(status_words())
def test_status_word_round_trip(status):
    """from_bits(to_bits(s)) == s for every status word."""
    assert StatusWord.from_bits(status.to_bits()) == status


@pytest.mark.parametrize('decode', [CommandWord.from_bits, StatusWord.from_bits])
@pytest.mark.parametrize('bits', [-5, -1, 0x10000, 1 << 40, True, 1.0, '0x2C01', None])
def test_bits_that_are_not_16_data_bits_are_a_bad_word(decode, bits):
    """A decoder fed anything but an int in 0..0xFFFF raises the link's WordFormatError (the
    fault campaign's fuzz found -5 and -7 raising EncodeRangeError, a usage error)."""
    with pytest.raises(WordFormatError):
        decode(bits)


@given(st.integers(0, 30), st.integers(1, 7))
def test_status_word_reserved_bits_refused(address, reserved):
    """A status word with any of the reserved bits 7-5 set is a WordFormatError."""
    with pytest.raises(WordFormatError):
        StatusWord.from_bits((address << 11) | (reserved << 5))


def test_command_word_field_ranges_refused():
    """Out-of-range fields and wrong T/R for a defined mode code raise specific errors."""
    with pytest.raises(EncodeRangeError):
        CommandWord.data_transfer(32, False, 1, 1)
    with pytest.raises(EncodeRangeError):
        CommandWord.data_transfer(1, False, 1, 33)
    with pytest.raises(EncodeRangeError):
        CommandWord.data_transfer(1, False, 1, 0)
    with pytest.raises(EncodeRangeError):
        CommandWord(1, False, 0, word_count=3, mode_code=None)
    with pytest.raises(WordFormatError):
        CommandWord.mode(1, ModeCode.TRANSMIT_VECTOR_WORD, transmit=False)


@settings(max_examples=300)
@given(transfers())
def test_transfer_round_trip_every_format(transfer):
    """parse_transfer(transfer_segments(t)) == t for all ten message formats."""
    assert parse_transfer(transfer_segments(transfer)) == transfer


def test_every_format_is_classified():
    """One hand-built transfer per format: transfer_format tells all ten apart."""
    formats = {
        Transfer(
            CommandWord.data_transfer(1, False, 1, 1), (0,), statuses=(StatusWord(1),)
        ).format,
        Transfer(CommandWord.data_transfer(1, True, 1, 1), (0,), statuses=(StatusWord(1),)).format,
        Transfer(
            CommandWord.data_transfer(2, False, 1, 1),
            (0,),
            CommandWord.data_transfer(1, True, 1, 1),
            (StatusWord(1), StatusWord(2)),
        ).format,
        Transfer(
            CommandWord.mode(1, ModeCode.TRANSMIT_STATUS_WORD), statuses=(StatusWord(1),)
        ).format,
        Transfer(
            CommandWord.mode(1, ModeCode.TRANSMIT_VECTOR_WORD), (7,), statuses=(StatusWord(1),)
        ).format,
        Transfer(
            CommandWord.mode(1, ModeCode.SYNCHRONIZE_WITH_DATA_WORD),
            (7,),
            statuses=(StatusWord(1),),
        ).format,
        Transfer(CommandWord.data_transfer(31, False, 1, 1), (0,)).format,
        Transfer(
            CommandWord.data_transfer(31, False, 1, 1),
            (0,),
            CommandWord.data_transfer(1, True, 1, 1),
            (StatusWord(1),),
        ).format,
        Transfer(CommandWord.mode(31, ModeCode.SYNCHRONIZE)).format,
        Transfer(CommandWord.mode(31, ModeCode.SYNCHRONIZE_WITH_DATA_WORD), (7,)).format,
    }
    assert formats == set(TransferFormat)


def test_segments_of_each_terminal():
    """BC->RT puts [cmd, data...] from the BC then [status] from the RT; RT->BC the reverse."""
    command = CommandWord.data_transfer(4, False, 1, 2)
    segments = transfer_segments(Transfer(command, (1, 2), statuses=(StatusWord(4),)))
    assert segments == [
        BusSegment('bc', (command.to_wire(), data_word(1), data_word(2))),
        BusSegment('rt', (StatusWord(4).to_wire(),)),
    ]
    poll = CommandWord.data_transfer(4, True, 2, 2)
    segments = transfer_segments(Transfer(poll, (5, 6), statuses=(StatusWord(4),)))
    assert segments == [
        BusSegment('bc', (poll.to_wire(),)),
        BusSegment('rt', (StatusWord(4).to_wire(), data_word(5), data_word(6))),
    ]


def test_rt_to_rt_segments_order():
    """RT->RT: BC sends receive then transmit command; transmitter status+data; receiver status."""
    rx = CommandWord.data_transfer(2, False, 3, 2)
    tx = CommandWord.data_transfer(1, True, 4, 2)
    transfer = Transfer(rx, (9, 8), tx, (StatusWord(1), StatusWord(2)))
    assert transfer_segments(transfer) == [
        BusSegment('bc', (rx.to_wire(), tx.to_wire())),
        BusSegment('rt', (StatusWord(1).to_wire(), data_word(9), data_word(8))),
        BusSegment('rt', (StatusWord(2).to_wire(),)),
    ]


def test_bad_segments_raise_specific_errors():
    """Each class of bad segment is refused with its own error and returns nothing."""
    command = CommandWord.data_transfer(4, False, 1, 2)
    good = bc_segment(command, (1, 2))
    with pytest.raises(SyncError):
        decode_bc_segment(BusSegment('bc', (data_word(command.to_bits()),)))
    with pytest.raises(WordCountMismatch):
        decode_bc_segment(BusSegment('bc', good.words[:2]))
    with pytest.raises(SyncError):
        decode_bc_segment(
            BusSegment(
                'bc', (good.words[0], good.words[1], encode_wire_word(SyncType.COMMAND_STATUS, 2))
            )
        )
    with pytest.raises(ParityError):
        decode_bc_segment(BusSegment('bc', (good.words[0], good.words[1] ^ 1, good.words[2])))
    with pytest.raises(SyncError):
        decode_rt_segment(BusSegment('rt', (data_word(StatusWord(4).to_bits()),)))
    with pytest.raises(AddressMismatch):
        decode_rt_segment(rt_segment(StatusWord(5)), 0, 4)
    with pytest.raises(WordCountMismatch):
        decode_rt_segment(rt_segment(StatusWord(4), (1,)), 2, 4)
    with pytest.raises(LengthError):
        BusSegment('bc', ())
    with pytest.raises(LengthError):
        BusSegment('rt', tuple([data_word(0)] * 34))
    with pytest.raises(WordFormatError):
        BusSegment('xx', (0,))


def test_busy_rt_may_omit_data():
    """A busy or message-error RT may answer with its status word alone (standard's rule)."""
    poll = CommandWord.data_transfer(4, True, 2, 3)
    content = decode_rt_segment(rt_segment(StatusWord(4, busy=True)), 3, 4)
    assert content.data == ()
    with pytest.raises(WordCountMismatch):
        decode_rt_segment(rt_segment(StatusWord(4)), 3, 4)
    transfer = parse_transfer([bc_segment(poll), rt_segment(StatusWord(4, message_error=True))])
    assert transfer.data == ()


def test_parse_transfer_order_and_timeouts():
    """Missing answers need timed_out; extra or misplaced segments are SegmentOrderError."""
    poll = CommandWord.data_transfer(4, True, 2, 1)
    with pytest.raises(SegmentOrderError):
        parse_transfer([bc_segment(poll)])
    timed_out = parse_transfer([bc_segment(poll)], timed_out=True)
    assert timed_out.no_response and timed_out.data == () and timed_out.statuses == ()
    with pytest.raises(SegmentOrderError):
        parse_transfer([rt_segment(StatusWord(4), (1,))])
    with pytest.raises(SegmentOrderError):
        parse_transfer(
            [bc_segment(poll), rt_segment(StatusWord(4), (1,)), rt_segment(StatusWord(4))]
        )
    rx = CommandWord.data_transfer(2, False, 3, 2)
    tx = CommandWord.data_transfer(1, True, 4, 3)
    with pytest.raises(WordCountMismatch):
        bc_segment(rx, (), tx)
    with pytest.raises(WordCountMismatch):
        decode_bc_segment(BusSegment('bc', (rx.to_wire(), tx.to_wire())))


def test_broadcast_rules():
    """Broadcast transmit, and broadcast of a mode code the standard forbids, are refused."""
    with pytest.raises(WordFormatError):
        bc_segment(CommandWord.data_transfer(31, True, 1, 1))
    with pytest.raises(WordFormatError):
        bc_segment(CommandWord.mode(31, ModeCode.TRANSMIT_STATUS_WORD))
    with pytest.raises(WordFormatError):
        decode_bc_segment(
            BusSegment('bc', (CommandWord.mode(31, ModeCode.TRANSMIT_BIT_WORD).to_wire(),))
        )


def test_timing_known_answers():
    """Formula: words on the bus * 20 us + responses * 8 us (no-response: BC words * 20 + 14).
    BC->RT 4 words (1+4+1)*20+8 = 128; RT->BC 32 (1+1+32)*20+8 = 688; RT->RT 3
    (2+1+3+1)*20+2*8 = 156; mode no data 2*20+8 = 48; mode+data 3*20+8 = 68; broadcast BC->RT 2
    words 3*20 = 60; broadcast RT->RT 2 (2+1+2)*20+8 = 108; broadcast mode 20; no response BC->RT
    4: 5*20+14 = 114; RT->BC: 20+14 = 34."""
    assert transfer_time_us(CommandWord.data_transfer(1, False, 1, 4)) == 128.0
    assert transfer_time_us(CommandWord.data_transfer(1, True, 1, 32)) == 688.0
    assert (
        transfer_time_us(
            CommandWord.data_transfer(2, False, 1, 3), CommandWord.data_transfer(1, True, 1, 3)
        )
        == 156.0
    )
    assert transfer_time_us(CommandWord.mode(1, ModeCode.TRANSMIT_STATUS_WORD)) == 48.0
    assert transfer_time_us(CommandWord.mode(1, ModeCode.TRANSMIT_VECTOR_WORD)) == 68.0
    assert transfer_time_us(CommandWord.data_transfer(31, False, 1, 2)) == 60.0
    assert (
        transfer_time_us(
            CommandWord.data_transfer(31, False, 1, 2), CommandWord.data_transfer(1, True, 1, 2)
        )
        == 108.0
    )
    assert transfer_time_us(CommandWord.mode(31, ModeCode.SYNCHRONIZE)) == 20.0
    assert transfer_time_us(CommandWord.data_transfer(1, False, 1, 4), responded=False) == 114.0
    assert transfer_time_us(CommandWord.data_transfer(1, True, 1, 4), responded=False) == 34.0
    slow = BusTiming(response_time_us=12.0)
    assert transfer_time_us(CommandWord.data_transfer(1, False, 1, 4), timing=slow) == 132.0


def test_frame_load_known_answer():
    """Two transfers of 128 and 48 us plus a 4 us gap each = 184 us of a 50 ms frame = 0.368 %."""
    load = frame_load([128.0, 48.0], 0.05)
    assert load.busy_us == 184.0
    assert load.utilization == pytest.approx(184.0 / 50000.0, rel=0, abs=1e-15)
    assert load.fits
    assert not frame_load([30000.0, 30000.0], 0.05).fits


def test_timing_model_ranges():
    """Response time outside 4..12 us and gaps below 4 us are refused."""
    with pytest.raises(EncodeRangeError):
        BusTiming(response_time_us=3.0)
    with pytest.raises(EncodeRangeError):
        BusTiming(response_time_us=13.0)
    with pytest.raises(EncodeRangeError):
        BusTiming(intermessage_gap_us=2.0)


def test_errors_are_link_errors():
    """Every error raised for bad bus input derives from LinkError (one package base)."""
    with pytest.raises(LinkError):
        decode_wire_word(-1)
