"""Tests of bus_controller: one transfer at a time, retry on the other bus, bus switch, overrun."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_ground_inspection.bus_controller import (
    BusController,
    PlannedTransfer,
    SendSegment,
    other_bus,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import (
    Bus,
    CommandWord,
    StatusWord,
    decode_bc_segment,
    rt_segment,
    transfer_time_us,
)

RT = 10
RECEIVE = PlannedTransfer('rx', CommandWord.data_transfer(RT, False, 1, 2), (0x1234, 0x0042))
TRANSMIT = PlannedTransfer('tx', CommandWord.data_transfer(RT, True, 3, 3))


def answer(send: SendSegment, **flags: bool) -> object:
    """The RT segment a healthy RT 10 gives to `send` (data 1, 2, 3 for a transmit)."""
    head = decode_bc_segment(send.segment)
    data = (1, 2, 3)[: head.rt_data_words] if not flags else ()
    return rt_segment(StatusWord(RT, **flags), data)


def test_transfers_go_one_at_a_time_on_the_primary_bus():
    """The next command goes out only after the answer to the previous one; results carry data."""
    bc = BusController()
    step = bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    assert [s.bus for s in step.sends] == [Bus.A]
    assert decode_bc_segment(step.sends[0].segment).data == (0x1234, 0x0042)
    step2 = bc.on_rt_segment(Bus.A, answer(step.sends[0]), 0.001)
    assert step2.results[0].ok and step2.results[0].transfer is RECEIVE
    assert decode_bc_segment(step2.sends[0].segment).command == TRANSMIT.command
    step3 = bc.on_rt_segment(Bus.A, answer(step2.sends[0]), 0.002)
    assert step3.results[0].data == (1, 2, 3) and step3.frame_done and not bc.busy
    assert bc.counters[Bus.A].transfers == 2 and bc.counters[Bus.B].transfers == 0


def test_no_response_on_a_is_retried_on_b():
    """A transfer unanswered past the deadline on A is sent again on B and completes there."""
    bc = BusController(response_timeout_s=0.02)
    first = bc.start_frame([TRANSMIT], 0.0).sends[0]
    assert bc.on_tick(0.019).sends == ()
    retry = bc.on_tick(0.025).sends
    assert [s.bus for s in retry] == [Bus.B]
    assert retry[0].segment == first.segment
    done = bc.on_rt_segment(Bus.B, answer(retry[0]), 0.026)
    result = done.results[0]
    assert result.ok and result.bus is Bus.B and result.retried and result.data == (1, 2, 3)
    a, b = bc.counters[Bus.A], bc.counters[Bus.B]
    assert (a.transfers, a.no_responses, b.transfers, b.retries) == (1, 1, 1, 1)
    cmd = TRANSMIT.command
    assert a.busy_us == transfer_time_us(cmd, responded=False) + 4.0
    assert b.busy_us == transfer_time_us(cmd) + 4.0


@pytest.mark.parametrize('flag', ['message_error', 'busy'])
def test_message_error_or_busy_status_is_retried(flag):
    """A status word with message error or busy counts as a message error and is retried."""
    bc = BusController()
    send = bc.start_frame([RECEIVE], 0.0).sends[0]
    retry = bc.on_rt_segment(Bus.A, answer(send, **{flag: True}), 0.001)
    assert retry.results == () and [s.bus for s in retry.sends] == [Bus.B]
    assert bc.counters[Bus.A].message_errors == 1


def test_corrupted_answer_is_a_message_error():
    """An answer with a parity error is not accepted and the transfer is retried on B."""
    bc = BusController()
    send = bc.start_frame([TRANSMIT], 0.0).sends[0]
    good = answer(send)
    bad = type(good)('rt', (good.words[0], good.words[1] ^ 0x1, *good.words[2:]))
    step = bc.on_rt_segment(Bus.A, bad, 0.001)
    assert [s.bus for s in step.sends] == [Bus.B] and 'ParityError' in bc.last_error


def test_both_buses_silent_fails_the_transfer_and_moves_on():
    """No answer on A nor on B: the transfer fails (named) and the next one is sent."""
    bc = BusController(response_timeout_s=0.01)
    bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    bc.on_tick(0.01)
    step = bc.on_tick(0.02)
    assert not step.results[0].ok and 'no response on bus A' in step.results[0].failure
    assert 'no response on bus B' in step.results[0].failure
    assert decode_bc_segment(step.sends[0].segment).command == TRANSMIT.command


def test_answers_on_the_wrong_bus_are_unexpected():
    """An RT segment on the bus with no transfer in flight is counted and changes nothing."""
    bc = BusController()
    send = bc.start_frame([RECEIVE], 0.0).sends[0]
    assert bc.on_rt_segment(Bus.B, answer(send), 0.001) == type(bc.on_tick(0.0))()
    assert bc.counters[Bus.B].unexpected_responses == 1 and bc.busy


def test_primary_switches_after_consecutive_failures():
    """After switch_after_failures retries that only B answered, B becomes the primary bus."""
    bc = BusController(response_timeout_s=0.01, switch_after_failures=2)
    now = 0.0
    for _ in range(2):
        bc.start_frame([RECEIVE], now)
        retry = bc.on_tick(now + 0.01).sends[0]
        bc.on_rt_segment(Bus.B, answer(retry), now + 0.011)
        now += 0.05
    assert bc.primary is Bus.B and bc.bus_switches == 1
    assert bc.start_frame([RECEIVE], now).sends[0].bus is Bus.B


def test_unfinished_frame_is_cut_at_the_next_frame():
    """Transfers not done when the next frame starts fail as frame overrun."""
    bc = BusController()
    bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    step = bc.start_frame([TRANSMIT], 0.05)
    assert [r.failure for r in step.results] == ['frame overrun', 'frame overrun']
    assert bc.frame_overruns == 1 and step.sends[0].bus is Bus.A


def test_bad_settings_are_refused():
    """Out-of-range timeout or switch count raise ConfigError naming the setting."""
    with pytest.raises(ConfigError, match='response_timeout_s'):
        BusController(response_timeout_s=0.0)
    with pytest.raises(ConfigError, match='switch_after_failures'):
        BusController(switch_after_failures=0)
    assert other_bus(Bus.A) is Bus.B and other_bus(Bus.B) is Bus.A


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.sampled_from(['ok', 'silent', 'error']), min_size=1, max_size=40),
    st.integers(1, 6),
)
def test_every_planned_transfer_gets_exactly_one_result(behaviour, n_transfers):
    """Under any answer pattern each transfer ends once, in order, and counters add up."""
    bc = BusController(response_timeout_s=0.01, switch_after_failures=1000)
    plan = [RECEIVE if i % 2 else TRANSMIT for i in range(n_transfers)]
    step = bc.start_frame(plan, 0.0)
    results, attempts, now, pattern = [], 1, 0.0, iter(behaviour)
    while bc.busy:
        send = step.sends[-1]
        kind = next(pattern, 'ok')
        now += 0.001
        if kind == 'ok':
            step = bc.on_rt_segment(send.bus, answer(send), now)
        elif kind == 'error':
            step = bc.on_rt_segment(send.bus, answer(send, message_error=True), now)
        else:
            now += 0.01
            step = bc.on_tick(now)
        results.extend(step.results)
        attempts += len(step.sends)
    assert [r.transfer for r in results] == plan
    assert sum(c.transfers for c in bc.counters.values()) == attempts
    failures = sum(c.no_responses + c.message_errors for c in bc.counters.values())
    assert failures == sum(1 + r.retried for r in results if not r.ok) + sum(
        r.retried for r in results if r.ok
    )


def test_wall_guard_delays_the_no_response_decision():
    """With a wall guard a sim deadline alone is no no-response; sim and wall together are."""
    bc = BusController(response_timeout_s=0.02, response_timeout_wall_s=0.005)
    bc.start_frame([TRANSMIT], 0.0, wall_s=100.0)
    assert bc.on_tick(0.05, wall_s=100.001).sends == ()
    assert [s.bus for s in bc.on_tick(0.05, wall_s=100.006).sends] == [Bus.B]
    bc2 = BusController(response_timeout_s=0.02, response_timeout_wall_s=0.005)
    bc2.start_frame([TRANSMIT], 0.0, wall_s=100.0)
    bc2.start_frame([RECEIVE], 0.05, wall_s=100.002)
    assert bc2.frame_overruns == 1 and bc2.counters[Bus.A].no_responses == 0


def test_late_answer_to_a_timed_out_transfer_is_ignored():
    """An answer shaped like the timed-out transfer is counted late, not an error of the next."""
    bc = BusController(response_timeout_s=0.01)
    first = bc.start_frame([TRANSMIT, RECEIVE], 0.0).sends[0]
    retry = bc.on_tick(0.01).sends[0]
    bc.on_tick(0.02)
    step = bc.on_rt_segment(Bus.A, answer(first), 0.021)
    assert step == type(step)() and bc.counters[Bus.A].late_responses == 1
    assert bc.counters[Bus.B].late_responses == 0 and retry.bus is Bus.B
