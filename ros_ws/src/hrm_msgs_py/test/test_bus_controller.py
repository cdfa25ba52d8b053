"""Tests of mil1553.bus_controller: both dispatch policies, retry on the other bus, bus
preference, overruns, late answers and the timing model.

WHOLE_FRAME is driven as the central controller drives the joint bus (a minor frame of seven RTs
answering through recording doubles); ONE_AT_A_TIME as the relay drives the ground bus (one RT).
"""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mil1553_rt_double import receive_command, terminal, transmit_command

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import (
    BcStep,
    Bus,
    BusController,
    CommandWord,
    Dispatch,
    LinkFaults,
    ModeCode,
    PlannedTransfer,
    RemoteTerminal,
    Send,
    StatusWord,
    TransferResult,
    decode_bc_segment,
    rt_segment,
    transfer_time_us,
)

JOINTS = tuple(range(1, 8))
RT = 10  # the ground bus's one RT
RECEIVE = PlannedTransfer('rx', CommandWord.data_transfer(RT, False, 1, 2), (0x1234, 0x0042))
TRANSMIT = PlannedTransfer('tx', CommandWord.data_transfer(RT, True, 3, 3))


def _frame() -> list[PlannedTransfer]:
    """A joint-bus minor frame: command and poll each RT 1..7, then RT 1's BIT word."""
    frame = []
    for rt in JOINTS:
        frame.append(PlannedTransfer('command', receive_command(rt), (0, 0, 0, 0, 0)))
        frame.append(PlannedTransfer('poll', transmit_command(rt)))
    frame.append(PlannedTransfer('bit', CommandWord.mode(1, ModeCode.TRANSMIT_BIT_WORD)))
    return frame


def _wave(rts: tuple[int, ...] = JOINTS, **settings: object) -> BusController:
    return BusController(rts, Dispatch.WHOLE_FRAME, **settings)


def _run(bc: BusController, rts: list[RemoteTerminal], frame, now_s: float = 0.0):
    """Drive one frame to completion; returns (outcomes, every send)."""
    log, outcomes = [], []
    step = bc.start_frame(frame, now_s)
    sends, t = list(step.sends), now_s
    outcomes += step.outcomes
    while True:
        while sends:
            send = sends.pop(0)
            log.append(send)
            for rt in rts:
                answer = rt.on_bc_segment(send.bus, send.segment, t)
                if answer is not None:
                    step = bc.on_rt_segment(send.bus, answer, t)
                    sends += step.sends
                    outcomes += step.outcomes
        if bc.deadline_s() is None:
            return outcomes, log
        t = bc.deadline_s()
        step = bc.poll(t)
        sends += step.sends
        outcomes += step.outcomes


def _rts() -> list[RemoteTerminal]:
    return [terminal(rt) for rt in JOINTS]


# ---- settings, shared vocabulary -------------------------------------------------------------


def test_bad_settings_are_refused_and_the_buses_pair():
    """Out-of-range timeouts or switch count raise ConfigError naming the setting; Bus.other
    pairs A and B."""
    for dispatch in Dispatch:
        with pytest.raises(ConfigError, match='response_timeout_s'):
            BusController((1,), dispatch, response_timeout_s=0.0)
        with pytest.raises(ConfigError, match='switch_after_failures'):
            BusController((1,), dispatch, switch_after_failures=0)
        with pytest.raises(ConfigError, match='response_timeout_wall_s'):
            BusController((1,), dispatch, response_timeout_wall_s=2.0)
    assert Bus.A.other is Bus.B and Bus.B.other is Bus.A


@pytest.mark.parametrize('dispatch', list(Dispatch))
def test_deadline_is_response_timeout_after_the_command(dispatch):
    """poll before the deadline does nothing; at the deadline the retry goes out on B."""
    bc = BusController((1,), dispatch, response_timeout_s=0.01)
    bc.start_frame([PlannedTransfer('command', receive_command(1), (0,) * 5)], 1.0)
    assert bc.deadline_s() == pytest.approx(1.01)
    assert bc.poll(1.009) == BcStep()
    assert bc.poll(1.01).sends[0].bus is Bus.B


@pytest.mark.parametrize('dispatch', list(Dispatch))
def test_timing_model_deadline_is_the_command_words_plus_the_no_response_timeout(dispatch):
    """With response_timeout_s None the deadline is the transfer's start plus its command words
    and the 14 us no-response timeout."""
    bc = BusController((1,), dispatch, response_timeout_s=None)
    command = transmit_command(1)
    bc.start_frame([PlannedTransfer('poll', command)], 2.0)
    assert bc.deadline_s() == pytest.approx(
        2.0 + transfer_time_us(command, responded=False) * 1e-6
    )
    assert transfer_time_us(command, responded=False) == 20.0 + 14.0


@pytest.mark.parametrize('dispatch', list(Dispatch))
def test_a_broadcast_completes_at_once_on_bus_a(dispatch):
    """A broadcast (no RT answers) is sent on A and reported OK at once; the next transfer
    goes out in the same step."""
    sync = CommandWord.mode(31, ModeCode.SYNCHRONIZE_WITH_DATA_WORD)
    frame = [PlannedTransfer('sync', sync, (7,)), PlannedTransfer('poll', transmit_command(1))]
    bc = BusController((1,), dispatch)
    step = bc.start_frame(frame, 0.0)
    assert [s.bus for s in step.sends] == [Bus.A, Bus.A]
    assert decode_bc_segment(step.sends[0].segment).data == (7,)
    assert [(o.transfer.kind, o.result) for o in step.outcomes] == [('sync', TransferResult.OK)]
    assert bc.busy_us[Bus.A] == transfer_time_us(sync) + 4.0


# ---- WHOLE_FRAME: the joint bus --------------------------------------------------------------


def test_healthy_frame_goes_out_in_one_wave_on_bus_a_and_all_ok():
    """The frame's commands all go out at the start on bus A; every transfer OK at once."""
    bc = _wave()
    sends = bc.start_frame(_frame(), 0.0).sends
    assert len(sends) == len(_frame()) and bc.busy
    bc = _wave()
    outcomes, log = _run(bc, _rts(), _frame())
    assert [o.result for o in outcomes] == [TransferResult.OK] * len(_frame())
    assert {s.bus for s in log} == {Bus.A} and len(log) == len(_frame())
    assert bc.counts[Bus.A]['transfers'] == len(_frame()) and not bc.counts[Bus.B]


def test_no_response_on_a_is_retried_on_b_and_b_becomes_preferred():
    """RT 3 dead on bus A: retried on B (counted), then B is its first choice next frame."""
    rts = _rts()
    rts[2].set_faults(LinkFaults(dead_bus='a'))
    bc = _wave()
    outcomes, _log = _run(bc, rts, _frame())
    rt3 = [o for o in outcomes if o.transfer.rt_address == 3]
    assert [(o.result, o.bus, o.attempts) for o in rt3] == [(TransferResult.OK, Bus.B, 2)] * 2
    assert bc.counts[Bus.A]['no_responses'] == 2 and bc.counts[Bus.B]['retries'] == 2
    assert bc.preferred[3] is Bus.B and bc.bus_switches == 1
    outcomes, _log = _run(bc, rts, _frame(), 0.05)
    assert all(o.result is TransferResult.OK and o.attempts == 1 for o in outcomes)
    assert bc.counts[Bus.A]['no_responses'] == 2


def test_silent_on_both_buses_reports_no_response_after_the_retry():
    """RT 5 silent: command and poll fail on A, then on B; the other RTs are unaffected."""
    rts = _rts()
    rts[4].set_faults(LinkFaults(no_response=True))
    bc = _wave()
    outcomes, _log = _run(bc, rts, _frame())
    rt5 = [o.result for o in outcomes if o.transfer.rt_address == 5]
    assert rt5 == [TransferResult.NO_RESPONSE] * 2
    assert all(o.attempts == 2 and o.bus is Bus.B for o in outcomes if o.transfer.rt_address == 5)
    others = [o.result for o in outcomes if o.transfer.rt_address not in (5,)]
    assert set(others) == {TransferResult.OK}
    assert bc.preferred[5] is Bus.A


@pytest.mark.parametrize('kind', ['parity', 'sync'])
def test_word_errors_on_a_are_counted_by_kind_and_retried_on_b(kind):
    """RT 4 answers on bus A with a parity (sync) error: each is counted as a bad response and
    a parity (sync) error, retried on B, and B becomes its preferred bus."""
    rts = _rts()
    rts[3].set_faults(LinkFaults(word_error_bus='a', word_error_kind=kind))
    bc = _wave()
    outcomes, _log = _run(bc, rts, _frame())
    rt4 = [(o.result, o.bus, o.attempts) for o in outcomes if o.transfer.rt_address == 4]
    assert rt4 == [(TransferResult.OK, Bus.B, 2)] * 2
    assert bc.counts[Bus.A]['bad_responses'] == 2 and bc.counts[Bus.A][f'{kind}_errors'] == 2
    other = 'sync' if kind == 'parity' else 'parity'
    assert bc.counts[Bus.A][f'{other}_errors'] == 0 and bc.counts[Bus.B]['retries'] == 2
    # The damaged answers name no RT: matched to RT 4's own transfers at their deadline, so
    # no other RT's transfer is blamed and nothing counts as a late answer or a no-response.
    assert all(o.attempts == 1 for o in outcomes if o.transfer.rt_address != 4)
    assert bc.counts[Bus.A]['late_answers'] == 0 and bc.counts[Bus.A]['no_responses'] == 0
    assert bc.preferred[4] is Bus.B and rts[3].counts[f'a:{kind}_errors_sent'] == 2
    assert bc.failed_answers(Bus.A) == 2


def test_an_unreadable_answer_is_matched_to_the_transfer_left_unanswered():
    """With RT 1 and RT 4 both in flight, RT 4's damaged answer arriving first is not blamed on
    RT 1: RT 1's own answer completes it, and at the deadline the damaged answer (its status
    word sent with a data sync) fails RT 4's transfer, which is retried on bus B."""
    polls = [t for t in _frame() if t.rt_address in (1, 4) and t.command.transmit]
    frame = [next(t for t in polls if t.rt_address == j) for j in (1, 4)]
    rts = {j: terminal(j) for j in (1, 4)}
    rts[4].set_faults(LinkFaults(word_error_bus='a', word_error_kind='sync'))
    bc = _wave((1, 4), response_timeout_s=None)
    sends = bc.start_frame(frame, 0.0).sends
    answers = {
        j: rts[j].on_bc_segment(send.bus, send.segment, 0.0)
        for j, send in zip((1, 4), sends, strict=True)
    }
    assert bc.on_rt_segment(Bus.A, answers[4], 0.0) == BcStep()
    answered = bc.on_rt_segment(Bus.A, answers[1], 0.0)
    assert answered.sends == ()
    retry = bc.poll(bc.deadline_s())
    assert [(r.bus, r.segment.words[0] >> 11 & 0x1F) for r in retry.sends] == [(Bus.B, 4)]
    assert bc.counts[Bus.A]['sync_errors'] == 1 and bc.counts[Bus.A]['late_answers'] == 0
    assert [(o.transfer.rt_address, o.result) for o in answered.outcomes + retry.outcomes] == [
        (1, TransferResult.OK)
    ]


def test_message_error_status_is_retried_on_the_other_bus():
    """An answer with ME set counts as a message error and the transfer is retried."""
    bc = _wave((1,))
    transfer = _frame()[0]
    sends = bc.start_frame([transfer], 0.0).sends
    retry = bc.on_rt_segment(sends[0].bus, rt_segment(StatusWord(1, message_error=True)), 0.0)
    assert retry.sends[0].bus is Bus.B and bc.counts[Bus.A]['message_errors'] == 1
    done = bc.on_rt_segment(Bus.B, rt_segment(StatusWord(1)), 0.001)
    assert done.sends == () and done.outcomes[0].result is TransferResult.OK


def test_a_busy_answer_is_reported_busy_without_a_retry():
    """Without retry_busy a busy status completes the transfer as BUSY on its bus."""
    bc = _wave((1,))
    sends = bc.start_frame([_frame()[1]], 0.0).sends
    step = bc.on_rt_segment(sends[0].bus, rt_segment(StatusWord(1, busy=True)), 0.0)
    assert step.sends == () and [o.result for o in step.outcomes] == [TransferResult.BUSY]
    assert bc.counts[Bus.A]['busy'] == 1 and bc.failed_answers(Bus.A) == 0


def test_late_answers_are_ignored():
    """An answer from another RT or on the other bus does not close the open transfer."""
    bc = _wave((1, 2))
    bc.start_frame([_frame()[0]], 0.0)
    assert bc.on_rt_segment(Bus.A, rt_segment(StatusWord(2)), 0.0) == BcStep()
    assert bc.on_rt_segment(Bus.B, rt_segment(StatusWord(1)), 0.0) == BcStep()
    assert bc.busy and bc.counts[Bus.A]['late_answers'] == 1


def test_overrun_reports_the_unanswered_transfers_as_no_response():
    """Starting a frame while transfers are open counts an overrun; they end as no-response."""
    bc = _wave()
    bc.start_frame(_frame(), 0.0)
    outcomes = bc.start_frame(_frame(), 0.05).outcomes
    assert bc.overruns == 1
    addressed = [t for t in _frame() if not t.command.is_broadcast]
    assert [o.result for o in outcomes] == [TransferResult.NO_RESPONSE] * len(addressed)
    assert bc.counts[Bus.A]['no_responses'] == len(addressed)


def test_busy_time_follows_the_timing_model():
    """A healthy frame's bus-A time is the sum of the transfer times plus gaps."""
    bc = _wave()
    _run(bc, _rts(), _frame())
    expected = sum(transfer_time_us(t.command) + 4 for t in _frame())
    assert bc.busy_us[Bus.A] == pytest.approx(expected) and bc.busy_us[Bus.B] == 0.0


def test_timing_model_deadlines_queue_the_wave_on_each_bus():
    """With the timing model a wave's transfer starts when the one before it on its bus is
    done (words, response time, gap): its deadline is that start plus its no-response time."""
    bc = _wave((1,), response_timeout_s=None)
    first, second = _frame()[:2]
    sends = bc.start_frame([first, second], 0.0).sends
    assert bc.deadline_s() == pytest.approx(
        transfer_time_us(first.command, responded=False) * 1e-6
    )
    bc.on_rt_segment(Bus.A, terminal(1).on_bc_segment(Bus.A, sends[0].segment, 0.0), 0.0)
    start_us = transfer_time_us(first.command) + 4.0
    expected_us = start_us + transfer_time_us(second.command, responded=False)
    assert bc.deadline_s() == pytest.approx(expected_us * 1e-6)


def test_aperiodic_transfers_queue_behind_the_wave_and_complete_in_the_frame():
    """Sent mid-frame, an aperiodic transfer starts when the wave is off its bus; it is
    answered and reported like the wave's, and no frame is counted for it."""
    bc = _wave((1,), response_timeout_s=None)
    first, second = _frame()[:2]
    wave = bc.start_frame([first, second], 0.0).sends
    extra = PlannedTransfer('command', receive_command(1), (1, 2, 3, 4, 5))
    sent = bc.send_aperiodic([extra], 0.0001).sends
    assert [s.bus for s in sent] == [Bus.A] and bc.frames == 1 and bc.aperiodic_transfers == 1
    assert decode_bc_segment(sent[0].segment).data == (1, 2, 3, 4, 5)
    wave_us = sum(transfer_time_us(t.command) + 4.0 for t in (first, second))
    deadlines = sorted(a.deadline_s for a in bc._open)
    assert deadlines[-1] == pytest.approx(
        (wave_us + transfer_time_us(extra.command, responded=False)) * 1e-6
    )
    rt = terminal(1)
    outcomes = []
    for send in [*wave, *sent]:
        outcomes += bc.on_rt_segment(
            Bus.A, rt.on_bc_segment(Bus.A, send.segment, 0.0), 0.0
        ).outcomes
    assert [o.transfer for o in outcomes] == [first, second, extra]
    assert all(o.ok for o in outcomes) and bc.frame_done and bc.overruns == 0


def test_aperiodic_transfer_unanswered_at_the_next_frame_is_an_overrun():
    """It belongs to the frame it was sent in."""
    bc = _wave((1,))
    bc.start_frame([], 0.0)
    bc.send_aperiodic([_frame()[0]], 0.01)
    step = bc.start_frame([], 0.05)
    assert [o.result for o in step.outcomes] == [TransferResult.NO_RESPONSE]
    assert bc.overruns == 1


# ---- ONE_AT_A_TIME: the ground bus -----------------------------------------------------------


def _sequential(**settings: object) -> BusController:
    """The relay's BC: one transfer at a time, busy retried, switch after 3 failures."""
    return BusController(
        (RT,),
        Dispatch.ONE_AT_A_TIME,
        **{'switch_after_failures': 3, 'retry_busy': True, **settings},
    )


def answer(send: Send, **flags: bool) -> object:
    """The RT segment a healthy RT 10 gives to `send` (data 1, 2, 3 for a transmit)."""
    head = decode_bc_segment(send.segment)
    data = (1, 2, 3)[: head.rt_data_words] if not flags else ()
    return rt_segment(StatusWord(RT, **flags), data)


def test_transfers_go_one_at_a_time_on_the_primary_bus():
    """The next command goes out only after the answer to the previous one; results carry data."""
    bc = _sequential()
    step = bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    assert [s.bus for s in step.sends] == [Bus.A]
    assert decode_bc_segment(step.sends[0].segment).data == (0x1234, 0x0042)
    step2 = bc.on_rt_segment(Bus.A, answer(step.sends[0]), 0.001)
    assert step2.outcomes[0].ok and step2.outcomes[0].transfer is RECEIVE
    assert decode_bc_segment(step2.sends[0].segment).command == TRANSMIT.command
    step3 = bc.on_rt_segment(Bus.A, answer(step2.sends[0]), 0.002)
    assert step3.outcomes[0].data == (1, 2, 3) and bc.frame_done and not bc.busy
    assert bc.counts[Bus.A]['transfers'] == 2 and bc.counts[Bus.B]['transfers'] == 0


def test_no_response_on_a_is_retried_on_b():
    """A transfer unanswered past the deadline on A is sent again on B and completes there."""
    bc = _sequential(response_timeout_s=0.02)
    first = bc.start_frame([TRANSMIT], 0.0).sends[0]
    assert bc.poll(0.019).sends == ()
    retry = bc.poll(0.025).sends
    assert [s.bus for s in retry] == [Bus.B]
    assert retry[0].segment == first.segment
    done = bc.on_rt_segment(Bus.B, answer(retry[0]), 0.026)
    result = done.outcomes[0]
    assert result.ok and result.bus is Bus.B and result.retried and result.data == (1, 2, 3)
    a, b = bc.counts[Bus.A], bc.counts[Bus.B]
    assert (a['transfers'], a['no_responses'], b['transfers'], b['retries']) == (1, 1, 1, 1)
    cmd = TRANSMIT.command
    assert bc.busy_us[Bus.A] == transfer_time_us(cmd, responded=False) + 4.0
    assert bc.busy_us[Bus.B] == transfer_time_us(cmd) + 4.0


@pytest.mark.parametrize('flag', ['message_error', 'busy'])
def test_message_error_or_busy_status_is_retried(flag):
    """A status word with message error or busy counts as a failed answer and is retried."""
    bc = _sequential()
    send = bc.start_frame([RECEIVE], 0.0).sends[0]
    retry = bc.on_rt_segment(Bus.A, answer(send, **{flag: True}), 0.001)
    assert retry.outcomes == () and [s.bus for s in retry.sends] == [Bus.B]
    assert bc.failed_answers(Bus.A) == 1


def test_corrupted_answer_is_a_message_error():
    """An answer with a parity error is not accepted and the transfer is retried on B."""
    bc = _sequential()
    send = bc.start_frame([TRANSMIT], 0.0).sends[0]
    good = answer(send)
    bad = type(good)('rt', (good.words[0], good.words[1] ^ 0x1, *good.words[2:]))
    step = bc.on_rt_segment(Bus.A, bad, 0.001)
    assert [s.bus for s in step.sends] == [Bus.B] and 'ParityError' in bc.last_error
    assert bc.failed_answers(Bus.A) == 1 and bc.counts[Bus.A]['parity_errors'] == 1


def test_both_buses_silent_fails_the_transfer_and_moves_on():
    """No answer on A nor on B: the transfer fails (named) and the next one is sent."""
    bc = _sequential(response_timeout_s=0.01)
    bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    bc.poll(0.01)
    step = bc.poll(0.02)
    assert not step.outcomes[0].ok and 'no response on bus A' in step.outcomes[0].error
    assert 'no response on bus B' in step.outcomes[0].error
    assert step.outcomes[0].result is TransferResult.NO_RESPONSE
    assert decode_bc_segment(step.sends[0].segment).command == TRANSMIT.command


def test_answers_on_the_wrong_bus_are_unexpected():
    """An RT segment on the bus with no transfer in flight is counted and changes nothing."""
    bc = _sequential()
    send = bc.start_frame([RECEIVE], 0.0).sends[0]
    assert bc.on_rt_segment(Bus.B, answer(send), 0.001) == BcStep()
    assert bc.counts[Bus.B]['unexpected_answers'] == 1 and bc.busy


def test_primary_switches_after_consecutive_failures():
    """After switch_after_failures retries that only B answered, B becomes the primary bus."""
    bc = _sequential(response_timeout_s=0.01, switch_after_failures=2)
    now = 0.0
    for _ in range(2):
        bc.start_frame([RECEIVE], now)
        retry = bc.poll(now + 0.01).sends[0]
        bc.on_rt_segment(Bus.B, answer(retry), now + 0.011)
        now += 0.05
    assert bc.preferred[RT] is Bus.B and bc.bus_switches == 1
    assert bc.start_frame([RECEIVE], now).sends[0].bus is Bus.B


def test_aperiodic_transfer_waits_for_the_frame_or_goes_at_once_when_the_bus_is_idle():
    """Queued after the frame's waiting transfers (order kept); at once on an idle bus."""
    bc = _sequential()
    first = bc.start_frame([RECEIVE, TRANSMIT], 0.0).sends[0]
    extra = PlannedTransfer('extra', CommandWord.data_transfer(RT, False, 2, 1), (7,))
    assert bc.send_aperiodic([extra], 0.0001).sends == ()
    step = bc.on_rt_segment(Bus.A, answer(first), 0.001)
    assert decode_bc_segment(step.sends[0].segment).command == TRANSMIT.command
    step = bc.on_rt_segment(Bus.A, answer(step.sends[0]), 0.002)
    assert decode_bc_segment(step.sends[0].segment).command == extra.command
    step = bc.on_rt_segment(Bus.A, answer(step.sends[0]), 0.003)
    assert step.outcomes[0].transfer is extra and step.outcomes[0].ok and bc.frame_done
    idle = bc.send_aperiodic([extra], 0.01)
    assert decode_bc_segment(idle.sends[0].segment).data == (7,) and bc.busy
    done = bc.on_rt_segment(Bus.A, answer(idle.sends[0]), 0.0101)
    assert done.outcomes[0].ok and bc.frame_done
    assert bc.frames == 1 and bc.aperiodic_transfers == 2


def test_unfinished_frame_is_cut_at_the_next_frame():
    """Transfers not done when the next frame starts fail as frame overrun."""
    bc = _sequential()
    bc.start_frame([RECEIVE, TRANSMIT], 0.0)
    step = bc.start_frame([TRANSMIT], 0.05)
    assert [r.error for r in step.outcomes] == ['frame overrun', 'frame overrun']
    assert {r.result for r in step.outcomes} == {TransferResult.OVERRUN}
    assert bc.overruns == 1 and step.sends[0].bus is Bus.A


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.sampled_from(['ok', 'silent', 'error']), min_size=1, max_size=40),
    st.integers(1, 6),
)
def test_every_planned_transfer_gets_exactly_one_result(behaviour, n_transfers):
    """Under any answer pattern each transfer ends once, in order, and counters add up."""
    bc = _sequential(response_timeout_s=0.01, switch_after_failures=1000)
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
            step = bc.poll(now)
        results.extend(step.outcomes)
        attempts += len(step.sends)
    assert [r.transfer for r in results] == plan
    assert sum(c['transfers'] for c in bc.counts.values()) == attempts
    failures = sum(bc.counts[bus]['no_responses'] + bc.failed_answers(bus) for bus in Bus)
    assert failures == sum(1 + r.retried for r in results if not r.ok) + sum(
        r.retried for r in results if r.ok
    )


def test_wall_guard_delays_the_no_response_decision():
    """With a wall guard a sim deadline alone is no no-response; sim and wall together are."""
    bc = _sequential(response_timeout_s=0.02, response_timeout_wall_s=0.005)
    bc.start_frame([TRANSMIT], 0.0, wall_s=100.0)
    assert bc.poll(0.05, wall_s=100.001).sends == ()
    assert [s.bus for s in bc.poll(0.05, wall_s=100.006).sends] == [Bus.B]
    bc2 = _sequential(response_timeout_s=0.02, response_timeout_wall_s=0.005)
    bc2.start_frame([TRANSMIT], 0.0, wall_s=100.0)
    bc2.start_frame([RECEIVE], 0.05, wall_s=100.002)
    assert bc2.overruns == 1 and bc2.counts[Bus.A]['no_responses'] == 0


def test_late_answer_to_a_timed_out_transfer_is_ignored():
    """An answer shaped like the timed-out transfer is counted late, not an error of the next."""
    bc = _sequential(response_timeout_s=0.01)
    first = bc.start_frame([TRANSMIT, RECEIVE], 0.0).sends[0]
    retry = bc.poll(0.01).sends[0]
    bc.poll(0.02)
    step = bc.on_rt_segment(Bus.A, answer(first), 0.021)
    assert step == BcStep() and bc.counts[Bus.A]['late_answers'] == 1
    assert bc.counts[Bus.B]['late_answers'] == 0 and retry.bus is Bus.B
