"""Tests of bus_controller: frame waves, retry on the other bus, preferred bus, overruns."""

import pytest

from hrm_joint_sim.bus_controller import BusController, TransferResult, other_bus
from hrm_joint_sim.bus_schedule import ScheduleConfig, minor_frame, transfer_duration_us
from hrm_joint_sim.remote_terminal import JointRtApplication, LinkFaults, RemoteTerminal
from hrm_joint_sim.servo import Servo, ServoConfig
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import Bus, StatusWord, rt_segment

SCHEDULE = ScheduleConfig()


def _items(frame_index: int = 1):
    return [
        (
            t,
            (0, 0, 0, 0, 0)
            if t.command.word_count == 5 and not t.command.transmit
            else ((0,) if t.command.is_broadcast else ()),
        )
        for t in minor_frame(SCHEDULE, frame_index)
    ]


def _run(bc: BusController, rts: list[RemoteTerminal], items, now_s: float = 0.0):
    """Drive one frame to completion; returns (outcomes, every send)."""
    log = []
    sends = bc.start_frame(items, now_s)
    t = now_s
    while True:
        while sends:
            send = sends.pop(0)
            log.append(send)
            for rt in rts:
                answer = rt.on_bc_segment(send.bus, send.segment, t)
                if answer is not None:
                    sends += bc.on_rt_segment(send.bus, answer, t)
        if bc.deadline_s() is None:
            return bc.take_outcomes(), log
        t = bc.deadline_s()
        sends = bc.poll(t)


def _rts():
    return [RemoteTerminal(j, JointRtApplication(Servo(ServoConfig(), 0.0))) for j in range(1, 8)]


def test_healthy_frame_goes_out_in_one_wave_on_bus_a_and_all_ok():
    """The frame's commands all go out at the start on bus A; every transfer OK at once."""
    bc = BusController(tuple(range(1, 8)))
    sends = bc.start_frame(_items(), 0.0)
    assert len(sends) == len(_items()) and bc.awaiting_answer
    bc = BusController(tuple(range(1, 8)))
    outcomes, log = _run(bc, _rts(), _items())
    assert [o.result for o in outcomes] == [TransferResult.OK] * len(_items())
    assert {s.bus for s in log} == {Bus.A} and len(log) == len(_items())
    assert bc.counts[Bus.A]['transfers'] == len(_items()) and not bc.counts[Bus.B]


def test_no_response_on_a_is_retried_on_b_and_b_becomes_preferred():
    """RT 3 dead on bus A: retried on B (counted), then B is its first choice next frame."""
    rts = _rts()
    rts[2].set_faults(LinkFaults(dead_bus='a'))
    bc = BusController(tuple(range(1, 8)))
    outcomes, _log = _run(bc, rts, _items())
    rt3 = [o for o in outcomes if o.transfer.rt_address == 3]
    assert [(o.result, o.bus, o.attempts) for o in rt3] == [(TransferResult.OK, Bus.B, 2)] * 2
    assert bc.counts[Bus.A]['no_responses'] == 2 and bc.counts[Bus.B]['retries'] == 2
    assert bc.preferred[3] is Bus.B
    outcomes, _log = _run(bc, rts, _items(), 0.05)
    assert all(o.result is TransferResult.OK and o.attempts == 1 for o in outcomes)
    assert bc.counts[Bus.A]['no_responses'] == 2


def test_silent_on_both_buses_reports_no_response_after_the_retry():
    """RT 5 silent: command and poll fail on A, then on B; the other RTs are unaffected."""
    rts = _rts()
    rts[4].set_faults(LinkFaults(no_response=True))
    bc = BusController(tuple(range(1, 8)))
    outcomes, _log = _run(bc, rts, _items())
    rt5 = [o.result for o in outcomes if o.transfer.rt_address == 5]
    assert rt5 == [TransferResult.NO_RESPONSE] * 2
    assert all(o.attempts == 2 and o.bus is Bus.B for o in outcomes if o.transfer.rt_address == 5)
    others = [o.result for o in outcomes if o.transfer.rt_address not in (5,)]
    assert set(others) == {TransferResult.OK}


@pytest.mark.parametrize('kind', ['parity', 'sync'])
def test_word_errors_on_a_are_counted_by_kind_and_retried_on_b(kind):
    """RT 4 answers on bus A with a parity (sync) error: each is counted as a bad response and
    a parity (sync) error, retried on B, and B becomes its preferred bus."""
    rts = _rts()
    rts[3].set_faults(LinkFaults(word_error_bus='a', word_error_kind=kind))
    bc = BusController(tuple(range(1, 8)))
    outcomes, _log = _run(bc, rts, _items())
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


def test_an_unreadable_answer_is_matched_to_the_transfer_left_unanswered():
    """With RT 1 and RT 4 both in flight, RT 4's damaged answer arriving first is not blamed on
    RT 1: RT 1's own answer completes it, and at the deadline the damaged answer (its status
    word sent with a data sync) fails RT 4's transfer, which is retried on bus B."""
    polls = [(t, d) for t, d in _items() if t.rt_address in (1, 4) and t.command.transmit]
    items = [next(i for i in polls if i[0].rt_address == j) for j in (1, 4)]
    rts = {j: RemoteTerminal(j, JointRtApplication(Servo(ServoConfig(), 0.0))) for j in (1, 4)}
    rts[4].set_faults(LinkFaults(word_error_bus='a', word_error_kind='sync'))
    bc = BusController((1, 4), response_timeout_s=None)
    sends = bc.start_frame(items, 0.0)
    answers = {
        j: rts[j].on_bc_segment(send.bus, send.segment, 0.0)
        for j, send in zip((1, 4), sends, strict=True)
    }
    assert bc.on_rt_segment(Bus.A, answers[4], 0.0) == []
    assert bc.on_rt_segment(Bus.A, answers[1], 0.0) == []
    retry = bc.poll(bc.deadline_s())
    assert [(r.bus, r.segment.words[0] >> 11 & 0x1F) for r in retry] == [(Bus.B, 4)]
    assert bc.counts[Bus.A]['sync_errors'] == 1 and bc.counts[Bus.A]['late_answers'] == 0
    assert [(o.transfer.rt_address, o.result) for o in bc.take_outcomes()] == [
        (1, TransferResult.OK)
    ]


def test_message_error_status_is_retried_on_the_other_bus():
    """An answer with ME set counts as a message error and the transfer is retried."""
    bc = BusController((1,))
    transfer = minor_frame(SCHEDULE, 1)[0]
    sends = bc.start_frame([(transfer, (0, 0, 0, 0, 0))], 0.0)
    retry = bc.on_rt_segment(sends[0].bus, rt_segment(StatusWord(1, message_error=True)), 0.0)
    assert retry[0].bus is Bus.B and bc.counts[Bus.A]['message_errors'] == 1
    assert bc.on_rt_segment(Bus.B, rt_segment(StatusWord(1)), 0.001) == []
    assert bc.take_outcomes()[0].result is TransferResult.OK


def test_late_answers_are_ignored():
    """An answer from another RT or on the other bus does not close the open transfer."""
    bc = BusController((1, 2))
    transfer = minor_frame(SCHEDULE, 1)[0]
    bc.start_frame([(transfer, (0, 0, 0, 0, 0))], 0.0)
    assert bc.on_rt_segment(Bus.A, rt_segment(StatusWord(2)), 0.0) == []
    assert bc.on_rt_segment(Bus.B, rt_segment(StatusWord(1)), 0.0) == []
    assert bc.awaiting_answer and bc.counts[Bus.A]['late_answers'] == 1


def test_deadline_is_response_timeout_after_the_command():
    """poll before the deadline does nothing; at the deadline the retry goes out."""
    bc = BusController((1,), response_timeout_s=0.01)
    transfer = minor_frame(SCHEDULE, 1)[0]
    bc.start_frame([(transfer, (0, 0, 0, 0, 0))], 1.0)
    assert bc.deadline_s() == pytest.approx(1.01)
    assert bc.poll(1.009) == []
    assert bc.poll(1.01)[0].bus is Bus.B


def test_overrun_reports_the_unanswered_transfers_as_no_response():
    """Starting a frame while transfers are open counts an overrun; they end as no-response."""
    bc = BusController(tuple(range(1, 8)))
    bc.start_frame(_items(), 0.0)
    bc.start_frame(_items(), 0.05)
    outcomes = bc.take_outcomes()
    assert bc.overruns == 1
    addressed = [t for t, _d in _items() if not t.command.is_broadcast]
    assert [o.result for o in outcomes] == [TransferResult.NO_RESPONSE] * len(addressed)
    assert bc.counts[Bus.A]['no_responses'] == len(addressed)


def test_busy_time_follows_the_timing_model():
    """A healthy frame's bus-A time is the sum of the transfer times plus gaps."""
    bc = BusController(tuple(range(1, 8)))
    _run(bc, _rts(), _items())
    expected = sum(transfer_duration_us(t) + 4 for t, _d in _items())
    assert bc.busy_us[Bus.A] == pytest.approx(expected) and bc.busy_us[Bus.B] == 0.0


def test_other_bus_and_bad_timeout():
    """other_bus pairs A and B; a timeout outside [1e-4, 1] s is a ConfigError."""
    assert other_bus(Bus.A) is Bus.B and other_bus(Bus.B) is Bus.A
    with pytest.raises(ConfigError, match='response_timeout_s'):
        BusController((1,), response_timeout_s=0.0)
