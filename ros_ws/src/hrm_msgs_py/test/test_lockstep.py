"""The lockstep core: reports, admission, termination detection by counting, grants, drops."""

import pytest

from hrm_msgs_py.lockstep import (
    NO_WAKE,
    Agenda,
    LockstepCoordinator,
    LockstepError,
    Report,
    roster_from_json,
    roster_to_json,
)


class Participant:
    """A scripted participant: builds its successive reports."""

    def __init__(self, name: str, subscribed: dict[str, int] | None = None) -> None:
        self.name, self.seq = name, 0
        self.subscribed = subscribed or {}
        self.published: dict[str, int] = {}
        self.processed: dict[str, int] = {}
        self.incarnation = f'{name}-1'

    def report(
        self, phase: str = 'run', instant: int = -1, wake: int = NO_WAKE, busy: bool = False
    ) -> Report:
        self.seq += 1
        return Report(
            self.name,
            self.incarnation,
            self.seq,
            phase,
            instant,
            wake,
            busy,
            dict(self.published),
            dict(self.processed),
            dict(self.subscribed),
        )

    def publish(self, topic: str, count: int = 1) -> None:
        self.published[topic] = self.published.get(topic, 0) + count

    def process(self, topic: str, count: int = 1) -> None:
        self.processed[topic] = self.processed.get(topic, 0) + count


def started(
    *participants: Participant, wakes: dict[str, int] | None = None
) -> LockstepCoordinator:
    """A coordinator with the participants admitted and synced, nothing granted yet."""
    core = LockstepCoordinator(grace_s=1.0, expected=[p.name for p in participants])
    for p in participants:
        core.on_report(p.report('join'), 0.0)
    assert core.admit_pending()
    for p in participants:
        core.on_report(p.report(wake=(wakes or {}).get(p.name, NO_WAKE)), 0.0)
    return core


def test_report_and_roster_round_trip():
    report = Report('a', 'x1', 3, 'run', 50, 100, True, {'/t': 2}, {'/u': 1}, {'/u': 2})
    assert Report.from_json(report.to_json()) == report
    roster = {'a': ('x1', -1), 'b': ('y2', 50)}
    assert roster_from_json(roster_to_json(roster)) == roster


@pytest.mark.parametrize(
    'text', ['', '{}', '[1]', '{"name": "a"}', Report('a', 'x', 1, 'walk', 0, 0).to_json()]
)
def test_malformed_reports_and_rosters_are_refused(text):
    with pytest.raises(LockstepError):
        Report.from_json(text)
    with pytest.raises(LockstepError):
        roster_from_json(text if text != '{}' else '{"a": 1}')


def test_no_start_until_every_expected_participant_joined_and_synced():
    a, b = Participant('a'), Participant('b')
    core = LockstepCoordinator(grace_s=1.0, expected=['a', 'b'])
    core.on_report(a.report('join'), 0.0)
    core.admit_pending()
    core.on_report(a.report(wake=0), 0.0)
    assert core.next_grant(None, 0.0) is None  # b missing
    core.on_report(b.report('join'), 0.0)
    core.admit_pending()
    assert core.next_grant(None, 0.0) is None  # b admitted but not synced
    core.on_report(b.report(wake=50), 0.0)
    assert core.next_grant(None, 0.0) == 0


def test_grant_waits_for_every_message_to_be_processed():
    """Termination detection: b must process what a published before time moves on."""
    a, b = Participant('a'), Participant('b', subscribed={'/t': 1})
    core = started(a, b, wakes={'a': 0})
    core.granted(core.next_grant(None, 0.0))
    a.publish('/t', 2)
    core.on_report(a.report(instant=0, wake=50), 0.1)
    assert core.next_grant(None, 0.1) is None
    assert 'b: processed 0 of 2 on /t' in core.blocker()
    b.process('/t')
    core.on_report(b.report(instant=0), 0.1)
    assert core.next_grant(None, 0.1) is None
    b.process('/t')
    core.on_report(b.report(instant=0), 0.1)
    assert core.next_grant(None, 0.1) == 50


def test_subscription_multiplicity_and_surplus_before_the_publisher_reports():
    a, b = Participant('a'), Participant('b', subscribed={'/t': 2})
    core = started(a, b, wakes={'a': 0})
    core.granted(0)
    b.process('/t', 2)  # both subscriptions got it before a's report arrived
    core.on_report(b.report(instant=0), 0.1)
    assert core.blocker() is not None  # a surplus is no balance either
    a.publish('/t')
    core.on_report(a.report(instant=0, wake=10), 0.1)
    assert core.blocker() is None and core.next_grant(None, 0.1) == 10


def test_a_participant_with_something_due_must_report_that_instant():
    a, b = Participant('a'), Participant('b')
    core = started(a, b, wakes={'a': 0, 'b': 0})
    core.granted(0)
    core.on_report(a.report(instant=0, wake=20), 0.1)
    assert core.blocker() == 'b: has not processed 0 ns'
    core.on_report(b.report(instant=0, wake=30), 0.1)
    assert core.next_grant(None, 0.1) == 20
    core.granted(20)
    core.on_report(a.report(instant=20, wake=40), 0.1)
    assert core.next_grant(None, 0.1) == 30  # b had nothing due at 20: not waited for


def test_busy_holds_the_clock_and_own_wake_counts():
    a = Participant('a')
    core = started(a, wakes={'a': 0})
    core.granted(0)
    core.on_report(a.report(instant=0, wake=100, busy=True), 0.1)
    assert core.next_grant(5, 0.1) is None
    core.on_report(a.report(instant=0, wake=100), 0.2)
    assert core.next_grant(5, 0.2) == 5  # the clock's own wake-up (diagnostics)


def test_late_joiner_is_admitted_after_the_granted_instant_and_counts_from_there():
    a, late = Participant('a'), Participant('late', subscribed={'/t': 1})
    core = started(a, wakes={'a': 0})
    core.granted(0)
    a.publish('/t', 5)  # before the joiner: not expected of it
    core.on_report(a.report(instant=0, wake=50), 0.1)
    core.on_report(late.report('join'), 0.1)
    assert core.admit_pending()
    assert core.roster()['late'] == ('late-1', 0)
    assert core.next_grant(None, 0.1) is None  # not synced yet
    core.on_report(late.report(instant=0, wake=NO_WAKE), 0.1)
    assert core.next_grant(None, 0.1) == 50
    core.granted(50)
    a.publish('/t')
    core.on_report(a.report(instant=50, wake=100), 0.2)
    assert 'late: processed 0 of 1' in core.blocker()


def test_dead_participant_is_dropped_after_the_grace_period_and_its_surplus_absorbed():
    a, dead = Participant('a', subscribed={'/b': 1}), Participant('dead', subscribed={'/t': 1})
    core = started(a, dead, wakes={'a': 0})
    core.granted(0)
    a.publish('/t')
    core.on_report(a.report(instant=0, wake=50), 0.0)
    assert core.next_grant(None, 0.0) is None
    assert core.check_grace(0.5) == []  # within grace: a is alive, dead not yet
    core.on_report(a.report(instant=0, wake=50), 0.9)
    assert core.check_grace(0.9) == []
    dropped = core.check_grace(1.1)
    assert [d.name for d in dropped] == ['dead'] and 'silent' in dropped[0].reason
    assert core.next_grant(None, 1.1) == 50
    # A message the dead one sent but never reported: a lasting surplus, absorbed after grace.
    core.granted(50)
    a.process('/b')
    core.on_report(a.report(instant=50, wake=100), 1.2)
    assert core.next_grant(None, 1.2) is None
    core.check_grace(1.3)
    core.check_grace(1.7)
    core.on_report(a.report(instant=50, wake=100), 2.1)  # a's heartbeat: alive
    assert core.check_grace(2.1) == []
    assert core.check_grace(2.2) == [] and core.next_grant(None, 2.2) is None  # not yet
    core.check_grace(2.4)
    assert core.next_grant(None, 2.4) == 100


def test_a_stall_of_the_coordinator_itself_drops_nobody():
    """The clock's own process not scheduled for 3 grace periods: the members' reports of that
    time are still queued to it, so the first check after the stall drops nobody; a member that
    then stays silent while the clock watches is dropped a grace period later."""
    a, b = Participant('a'), Participant('b')
    core = started(a, b, wakes={'a': 0, 'b': 0})
    core.granted(0)
    core.on_report(a.report(instant=0, wake=50), 0.0)
    assert core.next_grant(None, 0.0) is None  # waits on b
    assert core.check_grace(0.0) == []
    assert core.check_grace(3.0) == []  # 3 s since the last check: the clock was not running
    core.on_report(a.report(instant=0, wake=50), 3.05)  # the queued heartbeats arrive
    for wall_s in (3.3, 3.6, 3.9):
        core.on_report(a.report(instant=0, wake=50), wall_s)
        assert core.check_grace(wall_s) == []
    dropped = core.check_grace(4.1)
    assert [d.name for d in dropped] == ['b'] and 'silent for 1.1 s' in dropped[0].reason


def test_restart_under_the_same_name_replaces_the_old_incarnation():
    a = Participant('a')
    core = started(a, wakes={'a': 0})
    core.granted(0)
    a.incarnation = 'a-2'
    core.on_report(a.report('join'), 0.1)
    assert 'a' not in core.members and core.dropped[-1].reason.startswith('restarted')
    assert core.admit_pending() and core.roster()['a'] == ('a-2', 0)


def test_leave_stops_the_waiting_at_once():
    a, b = Participant('a'), Participant('b')
    core = started(a, b, wakes={'a': 0, 'b': 0})
    core.granted(0)
    core.on_report(a.report(instant=0, wake=10), 0.1)
    core.on_report(b.report('leave'), 0.1)
    assert core.next_grant(None, 0.1) == 10 and core.dropped == []


def test_what_a_leaving_node_sent_after_its_last_report_is_counted():
    """A console that sends one more datagram and leaves before its next run report: the
    leave report's count is taken, so the reader's processing it balances (no surplus that
    would hold the clock for ever)."""
    console, notebook = Participant('console'), Participant('notebook', {'/udp': 1})
    core = started(console, notebook, wakes={'console': 0, 'notebook': 0})
    core.granted(0)
    console.publish('/udp', 2)
    core.on_report(console.report(instant=0, wake=10), 0.1)
    notebook.process('/udp', 2)
    core.on_report(notebook.report(instant=0, wake=10), 0.1)
    assert core.next_grant(None, 0.1) == 10
    core.granted(10)
    core.on_report(notebook.report(instant=10, wake=20), 0.15)
    console.publish('/udp')  # its last datagram, then it leaves
    core.on_report(console.report('leave'), 0.2)
    assert core.blocker() == 'notebook: processed 2 of 3 on /udp'  # it is still on its way
    notebook.process('/udp')
    core.on_report(notebook.report(instant=10, wake=20), 0.3)
    assert core.next_grant(None, 0.3) == 20 and core.published_totals() == {'/udp': 3}


def test_agenda_runs_periodic_tasks_on_whole_periods_and_deadlines_once_in_order():
    agenda, ran = Agenda(), []
    agenda.every(50, lambda: ran.append('frame'))
    agenda.every(50, lambda: ran.append('ground'), phase_ns=25)
    assert agenda.next_wake_ns() == NO_WAKE  # not started
    agenda.start(-1)
    assert agenda.next_wake_ns() == 0
    agenda.run_due(0)
    cancel = agenda.at(30, lambda: ran.append('cancelled'), now_ns=0)
    agenda.at(25, lambda: ran.append('deadline'), now_ns=0)
    cancel.cancel()
    assert agenda.next_wake_ns() == 25
    agenda.run_due(25)
    agenda.run_due(50)
    assert ran == ['frame', 'ground', 'deadline', 'frame']
    late = Agenda()
    late.every(50, lambda: None, phase_ns=25)
    late.start(60)  # joined after 60: first boundary 75
    assert late.next_wake_ns() == 75
    with pytest.raises(LockstepError):
        late.every(50, lambda: None, phase_ns=50)
