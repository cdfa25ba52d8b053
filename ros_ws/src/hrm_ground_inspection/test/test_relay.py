"""Tests of relay: datagrams -> ground bus segments and back, bad input dropped, e-stop latch."""

import copy
import math
import random
import struct
import zlib

import pytest
from ground_rt_double import GroundRtDouble
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_ground_inspection.relay import (
    GroundInspectionRelay,
    RelayConfig,
    RelayStep,
    worst_case_frame_load,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.link_faults import LinkFaultConfig, LinkFaultInjector
from hrm_msgs_py.mil1553 import Bus, decode_bc_segment
from hrm_msgs_py.protocol.joint_codec import ANGLE_LSB_RAD, VELOCITY_LSB_RAD_S
from hrm_msgs_py.protocol.states import JointFault, RigCommand, RigState, TaskState
from hrm_msgs_py.protocol.udp import (
    Ack,
    EStop,
    JointCommandSet,
    JointTelemetrySet,
    MessageType,
    Nak,
    Pause,
    Start,
    Status,
)
from hrm_msgs_py.topics import UDP_NOTEBOOK_TO_INSPECTION
from hrm_msgs_py.udp_link import (
    HEADER,
    MAGIC,
    VERSION,
    DatagramWriter,
    decode_datagram,
    encode_datagram,
)

KEY = bytes(range(32))
PERIOD = 0.05


def command(i: int) -> JointCommandSet:
    """A joint command set whose values depend on i."""
    return JointCommandSet(
        i * PERIOD, tuple(0.01 * i + 0.1 * j for j in range(7)), tuple(0.001 * j for j in range(7))
    )


def run_frame(relay: GroundInspectionRelay, rt: GroundRtDouble, now_s: float) -> list[RelayStep]:
    """Start a frame at now_s, let the RT double answer on the bus it was asked on."""
    steps = [relay.on_tick(now_s)]
    t = now_s
    while relay.bc.busy:
        sends = steps[-1].bus_sends
        reply = rt.answer(sends[-1].bus, sends[-1].segment) if sends else None
        if reply is None:
            t += relay.config.response_timeout_s
            steps.append(relay.on_tick(t))
        else:
            t += 1e-4
            steps.append(relay.on_bus_segment(sends[-1].bus, reply, t))
    return steps


def datagrams_of(steps: list[RelayStep]) -> list[object]:
    """Decoded datagrams (payloads) the relay sent to the notebook in these steps."""
    return [decode_datagram(d).payload for s in steps for d in s.datagrams]


def snapshot(relay: GroundInspectionRelay) -> dict:
    """Relay state that a bad datagram must not change (everything but the counters)."""
    state = {
        k: copy.deepcopy(v)
        for k, v in vars(relay).items()
        if k not in ('counters', 'bc', '_writer', '_guard')
    }
    state['guard'] = (dict(relay._guard._highest), dict(relay._guard._seen))
    return state


def test_joint_command_datagram_becomes_ground_joint_commands():
    """A JointCommandSet is sent as RUN then SA 1 with the same values (codec LSB) and seq."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig(), KEY),
        GroundRtDouble(),
        DatagramWriter(),
    )
    payload = command(3)
    assert relay.on_datagram(notebook.encode(payload, 0), 0.01).accepted
    run_frame(relay, rt, 0.05)
    assert [r.command for r in rt.rig_commands] == [RigCommand.RUN]
    sent = rt.commands[-1]
    assert sent.sequence == notebook.last_sequence
    assert all(
        abs(a - b) <= ANGLE_LSB_RAD
        for a, b in zip(sent.positions_rad, payload.positions_rad, strict=True)
    )
    assert all(
        abs(a - b) <= VELOCITY_LSB_RAD_S
        for a, b in zip(sent.velocities_rad_s, payload.velocities_rad_s, strict=True)
    )
    assert relay.counters['commands_forwarded'] == 1 and relay.last_forwarded_sequence == 1


def test_frame_polls_state_and_sends_telemetry_to_the_notebook():
    """Each frame's state poll (+ health) becomes one JointTelemetrySet and decoded telemetry."""
    relay, rt = GroundInspectionRelay(RelayConfig()), GroundRtDouble(rig_state=RigState.RUN)
    steps = run_frame(relay, rt, 0.1)
    (telemetry,) = datagrams_of(steps)
    assert isinstance(telemetry, JointTelemetrySet)
    assert telemetry.positions_rad == pytest.approx(rt.positions_rad, abs=ANGLE_LSB_RAD)
    assert telemetry.joint_faults[6] == JointFault.ENCODER and telemetry.rig_state is RigState.RUN
    decoded = [s.telemetry for s in steps if s.telemetry is not None]
    assert len(decoded) == 1 and decoded[0].state.frame_counter == 1
    assert math.isclose(telemetry.sim_time_s, decoded[0].stamp_s)
    kinds = [
        decode_bc_segment(s.segment).command.subaddress for st_ in steps for s in st_.bus_sends
    ]
    assert kinds == [3, 4]


def test_health_is_polled_every_fourth_frame():
    """SA 4 goes out in frames 0, 4, 8 (and SA 3 in every frame)."""
    relay, rt = GroundInspectionRelay(RelayConfig()), GroundRtDouble()
    health_frames = []
    for frame in range(9):
        steps = run_frame(relay, rt, frame * PERIOD)
        subs = [
            decode_bc_segment(s.segment).command.subaddress for st_ in steps for s in st_.bus_sends
        ]
        assert subs.count(3) == 1
        if 4 in subs:
            health_frames.append(frame)
    assert health_frames == [0, 4, 8]


def test_no_response_on_bus_a_is_retried_on_bus_b():
    """With bus A dead the frame still completes on B and telemetry still flows."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig()),
        GroundRtDouble(silent_on=Bus.A),
        DatagramWriter(),
    )
    relay.on_datagram(notebook.encode(command(1), 0), 0.0)
    steps = run_frame(relay, rt, 0.05)
    buses = [s.bus for st_ in steps for s in st_.bus_sends]
    assert buses[:2] == [Bus.A, Bus.B]
    assert rt.commands and len(datagrams_of(steps)) == 1
    assert relay.bc.counts[Bus.A]['no_responses'] >= 1
    assert 1 <= relay.bc.counts[Bus.B]['retries'] <= relay.bc.counts[Bus.A]['no_responses']


def test_queued_commands_each_sent_once_and_stale_ones_dropped():
    """Two commands in one frame both go out; a third beyond the limit and old ones do not."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig(max_commands_per_frame=2)),
        GroundRtDouble(),
        DatagramWriter(),
    )
    for i in range(3):
        relay.on_datagram(notebook.encode(command(i), 0), 0.04)
    run_frame(relay, rt, 0.05)
    assert [c.sequence for c in rt.commands] == [2, 3]
    assert relay.counters['commands_superseded'] == 1
    relay.on_datagram(notebook.encode(command(4), 0), 0.06)
    run_frame(relay, rt, 0.5)
    assert [c.sequence for c in rt.commands] == [2, 3]
    assert relay.counters['commands_stale'] == 1


def test_estop_latches_and_start_clears():
    """A tagged ESTOP sends RigCommand ESTOP, refuses commands until a tagged START."""
    relay, rt = GroundInspectionRelay(RelayConfig(), KEY), GroundRtDouble()
    notebook = DatagramWriter(key=KEY)
    replies = relay.on_datagram(notebook.encode(EStop(), 0), 0.0).replies
    assert isinstance(decode_datagram(replies[0]).payload, Ack)
    relay.on_datagram(notebook.encode(command(1), 0), 0.01)
    run_frame(relay, rt, 0.05)
    assert [r.command for r in rt.rig_commands] == [RigCommand.ESTOP] and rt.commands == []
    assert relay.counters['commands_refused_estop'] == 1
    relay.on_datagram(notebook.encode(Start(7), 0), 0.06)
    relay.on_datagram(notebook.encode(command(2), 0), 0.07)
    run_frame(relay, rt, 0.1)
    assert [r.command for r in rt.rig_commands] == [RigCommand.ESTOP, RigCommand.RUN]
    assert len(rt.commands) == 1


def _forward_now(relay: GroundInspectionRelay, rt: GroundRtDouble, now_s: float) -> int:
    """`forward_now` at now_s, the RT double answering every transfer; the transfers sent."""
    step = relay.forward_now(now_s)
    sent = 0
    while step.bus_sends:
        send = step.bus_sends[-1]
        sent += 1
        step = relay.on_bus_segment(send.bus, rt.answer(send.bus, send.segment), now_s)
    assert not relay.bc.busy
    return sent


def test_the_first_command_of_a_stream_goes_out_at_once_with_run():
    """Between frames, RUN and the first command are sent at once (aperiodic); the commands
    after it, with the rig running, wait for the frames; a hold reported again starts over."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig(health_every_frames=1)),
        GroundRtDouble(),
        DatagramWriter(),
    )
    run_frame(relay, rt, 0.0)
    assert _forward_now(relay, rt, 0.01) == 0  # nothing queued
    relay.on_datagram(notebook.encode(command(1), 0), 0.012)
    assert _forward_now(relay, rt, 0.012) == 2
    assert [r.command for r in rt.rig_commands] == [RigCommand.RUN]
    assert rt.commands[-1].sequence == notebook.last_sequence
    assert relay.counters['commands_forwarded_at_once'] == 1 and relay.bc.frames == 1
    rt.rig_state = RigState.RUN
    run_frame(relay, rt, 0.05)  # polls the health: RUN
    relay.on_datagram(notebook.encode(command(2), 0), 0.06)
    assert _forward_now(relay, rt, 0.06) == 0 and len(rt.commands) == 1
    run_frame(relay, rt, 0.1)
    assert [c.sequence for c in rt.commands] == [1, 2] and len(rt.rig_commands) == 1
    rt.rig_state = RigState.WATCHDOG_HOLD
    run_frame(relay, rt, 0.15)
    relay.on_datagram(notebook.encode(command(3), 0), 0.16)
    assert _forward_now(relay, rt, 0.16) == 2 and len(rt.rig_commands) == 2


def test_a_start_while_running_sends_one_run_and_keeps_the_commands_in_order():
    """The old stream's last command, START, the new stream's first, all before the RUN is
    answered: one RUN, then both commands oldest first (a newer one never overtakes)."""
    relay, rt = GroundInspectionRelay(RelayConfig(), KEY), GroundRtDouble()
    notebook = DatagramWriter(key=KEY)
    relay.on_datagram(notebook.encode(command(1), 0), 0.0)
    run_frame(relay, rt, 0.0)
    rt.rig_state = RigState.RUN
    run_frame(relay, rt, 0.05)
    relay.on_datagram(notebook.encode(command(2), 0), 0.06)
    assert relay.forward_now(0.06).bus_sends == ()  # running: the frame takes it
    relay.on_datagram(notebook.encode(Start(7), 0), 0.06)
    pending = list(relay.forward_now(0.06).bus_sends)  # RUN goes out, the command waits
    relay.on_datagram(notebook.encode(command(3), 0), 0.06)
    assert relay.forward_now(0.06).bus_sends == ()  # queued behind them, no second RUN
    while pending:
        send = pending.pop()
        pending += relay.on_bus_segment(
            send.bus, rt.answer(send.bus, send.segment), 0.06
        ).bus_sends
    assert [r.command for r in rt.rig_commands] == [RigCommand.RUN, RigCommand.RUN]
    sequences = [c.sequence for c in rt.commands]
    assert sequences == sorted(set(sequences)) and len(sequences) == 3
    assert sequences[-1] == notebook.last_sequence
    assert relay.counters['failed:joint_commands'] == 0


def test_no_command_goes_out_at_once_while_an_estop_is_latched_or_pending():
    """The e-stop has the bus: no RUN, no command, until the frame has sent ESTOP."""
    relay, rt = GroundInspectionRelay(RelayConfig(), KEY), GroundRtDouble()
    operator, notebook = DatagramWriter(key=KEY), DatagramWriter()
    relay.on_datagram(operator.encode(EStop(), 0), 0.0)
    relay.on_datagram(notebook.encode(command(1), 0), 0.001)
    assert _forward_now(relay, rt, 0.001) == 0 and relay.counters['commands_refused_estop'] == 1
    relay.on_datagram(operator.encode(Start(7), 0), 0.002)  # latch cleared, ESTOP not yet sent
    relay.on_datagram(notebook.encode(command(2), 0), 0.003)
    assert _forward_now(relay, rt, 0.003) == 0 and rt.rig_commands == []
    run_frame(relay, rt, 0.05)  # ESTOP, then the command (the rig is still e-stopped)
    assert [r.command for r in rt.rig_commands] == [RigCommand.ESTOP] and len(rt.commands) == 1
    relay.on_datagram(notebook.encode(command(3), 0), 0.06)
    assert _forward_now(relay, rt, 0.06) == 2
    assert [r.command for r in rt.rig_commands] == [RigCommand.ESTOP, RigCommand.RUN]


def test_run_is_repeated_when_health_still_reports_hold():
    """Commands flowing while the polled rig state says WATCHDOG_HOLD send RUN again."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig(health_every_frames=1)),
        GroundRtDouble(),
        DatagramWriter(),
    )
    relay.on_datagram(notebook.encode(command(0), 0), 0.0)
    run_frame(relay, rt, 0.05)
    rt.rig_state = RigState.WATCHDOG_HOLD
    relay.on_datagram(notebook.encode(command(1), 0), 0.06)
    run_frame(relay, rt, 0.1)
    relay.on_datagram(notebook.encode(command(2), 0), 0.11)
    run_frame(relay, rt, 0.15)
    assert [r.command for r in rt.rig_commands] == [RigCommand.RUN, RigCommand.RUN]
    relay.on_datagram(notebook.encode(command(3), 0), 0.16)
    run_frame(relay, rt, 0.2)
    assert len(rt.rig_commands) == 2


def test_run_is_sent_for_a_fault_once_the_forwarded_commands_isolate_joints():
    """Health FAULT while commands flow: no RUN while the commands isolate no joint; the mask of
    a notebook command is copied into its SA 1 words, and once one that isolates a joint was
    forwarded, RUN goes out for the fault, at most once per health report."""
    relay, rt, notebook = (
        GroundInspectionRelay(RelayConfig(health_every_frames=1)),
        GroundRtDouble(),
        DatagramWriter(),
    )

    def send(i: int, mask: int) -> None:
        payload = JointCommandSet(i * PERIOD, (0.1,) * 7, (0.0,) * 7, mask)
        assert relay.on_datagram(notebook.encode(payload, 0), i * PERIOD).accepted

    send(0, 0)
    run_frame(relay, rt, 0.05)  # the first RUN
    rt.rig_state = RigState.FAULT
    for i, now_s in ((1, 0.1), (2, 0.15)):
        send(i, 0 if i == 1 else 0b1000)
        run_frame(relay, rt, now_s)
        assert len(rt.rig_commands) == 1
    assert [c.isolated_mask for c in rt.commands] == [0, 0, 0b1000]
    send(3, 0b1000)
    run_frame(relay, rt, 0.2)
    assert [r.command for r in rt.rig_commands] == [RigCommand.RUN, RigCommand.RUN]
    rt.rig_state = RigState.FAULT  # the controller did not clear it (another joint, say)
    send(4, 0b1000)
    run_frame(relay, rt, 0.25)  # the only health report since is the one the RUN frame polled
    assert len(rt.rig_commands) == 2
    send(5, 0b1000)
    run_frame(relay, rt, 0.3)
    assert len(rt.rig_commands) == 3 and relay.counters['run_for_isolated_fault'] == 2


def _bad_datagrams() -> list[tuple[str, bytes]]:
    """One datagram per class of bad input, with the error class expected."""
    good = DatagramWriter(sender_id=5, next_sequence=50).encode(command(1), 0)
    flipped = bytearray(good)
    flipped[30] ^= 0x04
    nan = JointCommandSet(0.0, (0.0,) * 7, (0.0,) * 7).to_bytes()
    nan = nan[:8] + bytes.fromhex('000000000000f87f') + nan[16:]
    head = HEADER.pack(MAGIC, VERSION, int(MessageType.JOINT_COMMAND), 0, 5, 60, 0, len(nan))
    nan_datagram = head + nan + struct.pack('<I', zlib.crc32(head + nan))
    wrong_key = DatagramWriter(key=b'x' * 32).encode(EStop(), 0)
    untagged_status = DatagramWriter().encode(Status(1, TaskState.IDLE, 0.0, 1.0, 0.0), 0)
    return [
        ('CrcError', bytes(flipped)),
        ('LengthError', good[:20]),
        ('PayloadError', nan_datagram),
        ('TagError', wrong_key),
        ('unexpected', untagged_status),
        ('LengthError', b''),
    ]


@pytest.mark.parametrize(
    'expected, data', _bad_datagrams(), ids=lambda value: value if isinstance(value, str) else ''
)
def test_bad_datagrams_are_dropped_and_change_no_state(expected, data):
    """Malformed, CRC-bad, NaN, wrong-tag or unexpected datagrams are counted, state unchanged."""
    relay, rt = GroundInspectionRelay(RelayConfig(), KEY), GroundRtDouble()
    relay.on_datagram(DatagramWriter(sender_id=5).encode(command(0), 0), 0.0)
    before = snapshot(relay)
    outcome = relay.on_datagram(data, 0.01)
    assert not outcome.accepted
    assert snapshot(relay) == before
    if expected == 'unexpected':
        assert relay.counters['unexpected_type'] == 1
    else:
        assert relay.counters[f'bad:{expected}'] == 1 and expected in outcome.reason
    if expected == 'TagError':
        assert isinstance(decode_datagram(outcome.replies[0]).payload, Nak)
    run_frame(relay, rt, 0.05)
    assert len(rt.commands) == 1


def test_replayed_estop_and_reordered_commands_are_refused():
    """A replayed tagged datagram gets a NAK; an older command sequence is dropped."""
    relay = GroundInspectionRelay(RelayConfig(), KEY)
    estop = encode_datagram(EStop(), sender_id=9, sequence=4, stamp_ns=0, key=KEY)
    assert relay.on_datagram(estop, 0.0).accepted
    outcome = relay.on_datagram(estop, 0.01)
    assert not outcome.accepted and relay.counters['bad:ReplayError'] == 1
    assert isinstance(decode_datagram(outcome.replies[0]).payload, Nak)
    relay2 = GroundInspectionRelay(RelayConfig())
    writer = DatagramWriter(sender_id=3, next_sequence=10)
    late = writer.encode(command(0), 0)
    assert relay2.on_datagram(writer.encode(command(1), 0), 0.0).accepted
    assert not relay2.on_datagram(late, 0.0).accepted
    assert relay2.counters['commands_out_of_order'] == 1


def test_an_older_start_delivered_after_a_newer_estop_does_not_clear_the_latch():
    """Tagged datagrams must be newer than the last accepted one: a START overtaken by the
    ESTOP sent after it is refused with a NAK and the e-stop stays latched."""
    relay, notebook = GroundInspectionRelay(RelayConfig(), KEY), DatagramWriter(key=KEY)
    start, estop = notebook.encode(Start(7), 0), notebook.encode(EStop(), 0)
    assert relay.on_datagram(estop, 0.0).accepted
    outcome = relay.on_datagram(start, 0.01)
    assert not outcome.accepted and relay.estop_latched
    assert isinstance(decode_datagram(outcome.replies[0]).payload, Nak)
    assert relay.counters['bad:ReplayError'] == 1 and relay.counters['estop_clears'] == 0


@pytest.mark.parametrize(
    'faults',
    [
        LinkFaultConfig(duplicate_fraction=0.2, seed=1),
        LinkFaultConfig(reorder_fraction=0.2, seed=2),
        LinkFaultConfig(corrupt_fraction=0.2, seed=3),
        LinkFaultConfig(loss_fraction=0.2, seed=4),
    ],
    ids=['duplicate', 'reorder', 'corrupt', 'loss'],
)
def test_link_faults_never_put_an_older_or_wrong_command_on_the_bus(faults):
    """With 20 % duplication, reordering, corruption or loss on the link from the notebook the
    relay forwards each intact command once, exactly as sent, in increasing sequence; what it
    refuses is counted as the fault injected (duplicate, out of order, CRC error)."""
    relay, rt, notebook = GroundInspectionRelay(RelayConfig()), GroundRtDouble(), DatagramWriter()
    injector = LinkFaultInjector(UDP_NOTEBOOK_TO_INSPECTION, faults)
    sent: dict[int, JointCommandSet] = {}
    for i in range(200):
        now_s = i * PERIOD
        sent[notebook.next_sequence] = command(i)
        for data in injector.apply(notebook.encode(command(i), round(now_s * 1e9))):
            relay.on_datagram(data, now_s + 0.01)
        run_frame(relay, rt, now_s + PERIOD / 2)
    sequences = [c.sequence for c in rt.commands]
    assert sequences == sorted(set(sequences))
    for forwarded in rt.commands:
        assert forwarded.positions_rad == pytest.approx(
            sent[forwarded.sequence].positions_rad, abs=ANGLE_LSB_RAD
        )
    counts, counters = injector.counts, relay.counters
    assert counts.dropped + counts.duplicated + counts.reordered + counts.corrupted > 20
    assert counters['commands_duplicate'] == counts.duplicated
    assert counters['commands_out_of_order'] == counts.reordered - counts.held
    assert counters['bad:CrcError'] == counters['datagrams_bad'] == counts.corrupted
    assert len(sequences) == 200 - counts.dropped - counts.reordered - counts.corrupted


def test_operator_commands_without_a_key_or_not_for_the_relay_are_refused():
    """Without a key ESTOP cannot be verified (NAK); a tagged PAUSE is refused with a reason."""
    relay = GroundInspectionRelay(RelayConfig(), key=None)
    outcome = relay.on_datagram(DatagramWriter(key=KEY).encode(EStop(), 0), 0.0)
    assert not outcome.accepted and not relay.estop_latched
    relay2 = GroundInspectionRelay(RelayConfig(), KEY)
    outcome = relay2.on_datagram(DatagramWriter(key=KEY).encode(Pause(1), 0), 0.0)
    nak = decode_datagram(outcome.replies[0]).payload
    assert isinstance(nak, Nak) and 'not handled' in nak.reason


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_bit_flips_never_change_state(seed):
    """Any single bit flip of a valid command datagram is dropped by the CRC, state unchanged."""
    rng = random.Random(seed)
    relay = GroundInspectionRelay(RelayConfig(), KEY)
    data = bytearray(DatagramWriter().encode(command(rng.randrange(10)), 0))
    bit = rng.randrange(len(data) * 8)
    data[bit // 8] ^= 1 << (bit % 8)
    before = snapshot(relay)
    assert not relay.on_datagram(bytes(data), 0.0).accepted
    assert snapshot(relay) == before


def test_frames_skipped_by_a_coarse_clock_are_counted():
    """A tick that jumps over frame boundaries starts one frame and counts the skipped ones."""
    relay, rt = GroundInspectionRelay(RelayConfig()), GroundRtDouble()
    run_frame(relay, rt, 0.0)
    run_frame(relay, rt, 0.2)
    assert relay.counters['frames_skipped'] == 3 and relay.bc.frames == 2


def test_config_validation_and_schedule_fit():
    """Bad settings name the parameter; the fullest frame fits its 50 ms period."""
    with pytest.raises(ConfigError, match='response_timeout_s'):
        RelayConfig(response_timeout_s=0.06)
    with pytest.raises(ConfigError, match='health_every_frames'):
        RelayConfig(health_every_frames=0)
    load = worst_case_frame_load(RelayConfig())
    assert load.busy_us == 88 + 2 * 648 + 648 + 388 + 5 * 4  # SA1: 30 words since the mask
    assert load.fits and worst_case_frame_load(RelayConfig(), all_retried=True).fits
