"""Lockstep simulated time: the coordinator (the clock's core) and a participant's agenda.

Pure Python (no rclpy). Time advances in *instants*. The coordinator grants an instant G (on
/clock); every participant runs what is due at G, and messages it publishes while at G carry G as
their stamp. The coordinator grants the next instant only when the graph is quiescent at G:

- every participant that had something due at G has reported that it processed G;
- for every tracked topic, every subscribing participant has processed every message published
  on it so far (termination detection by counting: each report carries the participant's
  cumulative published and processed counts per topic, and the coordinator compares
  `processed_s(T)` with `multiplicity_s(T) * (published(T) - published_at_admission_s(T))`);
- no participant is busy (the notebook while its planning worker runs).

The next instant is the earliest wake-up any participant asked for (HLA's time-advance request
and grant; PX4 SITL and Gazebo lockstep), so simulated time jumps over idle stretches and the
run's result never depends on how fast the host is. A participant that reports nothing for
`grace_s` of wall time while the graph waits on it (dead or hung) is dropped, reported, and the
graph goes on without it (wall time in which the coordinator itself did not run does not count);
it may have sent a few messages its last report did not count, so once a participant was
dropped, a surplus (more processed than published) that lasts `grace_s` is absorbed.

Participants join at a quiescent point: they are *admitted* after the instant the coordinator
last granted (`after_ns`), count only messages stamped later, and are waited for only once they
have answered the admission (synced). Reports and the roster travel as JSON text (readable with
`ros2 topic echo`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field

NO_WAKE = -1
"""wake_ns of a participant with nothing scheduled."""


class LockstepError(ValueError):
    """A malformed report or roster (the message is ignored; nothing changes)."""


@dataclass(frozen=True)
class Report:
    """What a participant tells the coordinator: where it is, what it counted, what it needs."""

    name: str
    incarnation: str
    seq: int
    phase: str  # 'join' | 'run' | 'leave'
    instant_ns: int  # last instant it processed (-1: none yet)
    wake_ns: int  # its next scheduled instant (NO_WAKE: none)
    busy: bool = False
    published: Mapping[str, int] = field(default_factory=dict)
    processed: Mapping[str, int] = field(default_factory=dict)
    subscribed: Mapping[str, int] = field(default_factory=dict)  # topic -> subscriptions

    def to_json(self) -> str:
        """Compact JSON (keys spelled out so an echo reads)."""
        return json.dumps(
            {
                'name': self.name,
                'incarnation': self.incarnation,
                'seq': self.seq,
                'phase': self.phase,
                'instant_ns': self.instant_ns,
                'wake_ns': self.wake_ns,
                'busy': self.busy,
                'published': dict(self.published),
                'processed': dict(self.processed),
                'subscribed': dict(self.subscribed),
            },
            separators=(',', ':'),
        )

    @classmethod
    def from_json(cls, text: str) -> Report:
        """Parse a report; LockstepError on any missing or mistyped field."""
        try:
            data = json.loads(text)
            report = cls(
                str(data['name']),
                str(data['incarnation']),
                int(data['seq']),
                str(data['phase']),
                int(data['instant_ns']),
                int(data['wake_ns']),
                bool(data['busy']),
                _counts(data['published']),
                _counts(data['processed']),
                _counts(data['subscribed']),
            )
        except (ValueError, KeyError, TypeError, AttributeError) as error:
            raise LockstepError(f'bad lockstep report: {error}') from None
        if report.phase not in ('join', 'run', 'leave'):
            raise LockstepError(f'bad lockstep report phase {report.phase!r}')
        return report


def _counts(value: object) -> dict[str, int]:
    if not isinstance(value, dict):
        raise TypeError('counts must be an object')
    return {str(k): int(v) for k, v in value.items()}


def roster_to_json(members: Mapping[str, tuple[str, int]]) -> str:
    """Roster text: name -> (incarnation, after_ns)."""
    return json.dumps(
        {
            name: {'incarnation': inc, 'after_ns': after}
            for name, (inc, after) in sorted(members.items())
        },
        separators=(',', ':'),
    )


def roster_from_json(text: str) -> dict[str, tuple[str, int]]:
    """Parse roster text; LockstepError when malformed."""
    try:
        data = json.loads(text)
        return {
            str(name): (str(entry['incarnation']), int(entry['after_ns']))
            for name, entry in data.items()
        }
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise LockstepError(f'bad lockstep roster: {error}') from None


@dataclass
class _Member:
    report: Report
    after_ns: int
    base_published: dict[str, int]  # published totals when admitted
    base_processed: dict[str, int]  # its processed counts when admitted
    heard_wall_s: float
    synced: bool = False


@dataclass(frozen=True)
class Dropped:
    """A participant the coordinator stopped waiting for, and why."""

    name: str
    instant_ns: int
    reason: str


class LockstepCoordinator:
    """Grants instants when the graph is quiescent; admits, waits for and drops participants."""

    def __init__(
        self, grace_s: float = 2.0, expected: Iterable[str] = (), start_ns: int = 0
    ) -> None:
        if not (math.isfinite(grace_s) and 0.05 <= grace_s <= 600.0):
            raise LockstepError(f'grace_s {grace_s!r}: expected 0.05..600 s')
        self.grace_s = grace_s
        self.expected = frozenset(expected)
        """Names that must have joined before the first grant (a deterministic start)."""
        self.start_ns = start_ns
        self.granted_ns: int | None = None
        self.members: dict[str, _Member] = {}
        self.dropped: list[Dropped] = []
        self.grants = 0
        self.roster_version = 0
        self._pending: dict[str, tuple[Report, float]] = {}  # joiners waiting for admission
        self._totals: dict[str, int] = {}  # published per topic, every member ever admitted
        self._surplus_since_wall_s: float | None = None
        self._blocked_since_wall_s: float | None = None
        self._last_check_wall_s: float | None = None

    # ---- inputs ------------------------------------------------------------------------------

    def on_report(self, report: Report, wall_s: float) -> None:
        """Take a participant's report (join, run, leave or a heartbeat)."""
        member = self.members.get(report.name)
        if member is not None and member.report.incarnation != report.incarnation:
            # A restarted process under the same name: the old one is gone.
            self._retire(report.name, wall_s, 'restarted (a new process took its name)')
            member = None
        if report.phase == 'leave':
            self._pending.pop(report.name, None)
            if member is not None:
                if report.seq > member.report.seq:  # what it sent since its last report counts
                    self._count_published(member.report, report)
                self._retire(report.name, wall_s, '')
            return
        if member is None:
            if report.phase == 'join':
                self._pending[report.name] = (report, wall_s)
            return
        member.heard_wall_s = wall_s
        if report.phase == 'join' or report.seq < member.report.seq:
            return  # a heartbeat of a member that has not reported yet, or an old report
        self._count_published(member.report, report)
        member.report = report
        if report.phase == 'run' and report.instant_ns >= member.after_ns:
            member.synced = True

    def _count_published(self, old: Report, new: Report) -> None:
        """Add what a member published between two of its reports to the totals."""
        if old.published == new.published:
            return
        for topic in old.published.keys() | new.published.keys():
            delta = new.published.get(topic, 0) - old.published.get(topic, 0)
            if delta:
                self._totals[topic] = self._totals.get(topic, 0) + delta

    # ---- the decision ------------------------------------------------------------------------

    def admit_pending(self) -> bool:
        """Admit waiting joiners at a quiescent point; True when the roster changed."""
        if not self._pending or (self.granted_ns is not None and self.blocker() is not None):
            return False
        after = -1 if self.granted_ns is None else self.granted_ns
        for report, _ in self._pending.values():
            for topic, count in report.published.items():
                self._totals[topic] = self._totals.get(topic, 0) + count
        for name, (report, heard) in sorted(self._pending.items()):
            self.members[name] = _Member(
                report, after, dict(self._totals), dict(report.processed), heard
            )
        self._pending.clear()
        self.roster_version += 1
        return True

    def roster(self) -> dict[str, tuple[str, int]]:
        """Admitted participants: name -> (incarnation, after_ns)."""
        return {name: (m.report.incarnation, m.after_ns) for name, m in self.members.items()}

    def published_totals(self) -> dict[str, int]:
        """Messages published so far per tracked topic, by every participant ever admitted."""
        return dict(self._totals)

    def blocker(self) -> str | None:
        """Why the current instant is not finished (None: quiescent)."""
        now = self.granted_ns
        for name, member in sorted(self.members.items()):
            report = member.report
            if not member.synced:
                return f'{name}: not synced after admission'
            if report.busy:
                return f'{name}: busy'
            if (
                now is not None
                and report.instant_ns < now
                and (report.wake_ns != NO_WAKE and report.wake_ns <= now)
            ):
                return f'{name}: has not processed {now} ns'
        if now is None:
            return None  # what was sent before the start is processed at the first instant
        return next((reason for _, reason, _ in self._unbalanced()), None)

    def _unbalanced(self) -> Iterator[tuple[str, str, int]]:
        """(member, reason, processed - expected) for each subscription not yet balanced."""
        totals = self._totals
        for name, member in self.members.items():
            report = member.report
            for topic, multiplicity in report.subscribed.items():
                expected = member.base_processed.get(topic, 0) + multiplicity * (
                    totals.get(topic, 0) - member.base_published.get(topic, 0)
                )
                processed = report.processed.get(topic, 0)
                if processed != expected:
                    yield (
                        name,
                        f'{name}: processed {processed} of {expected} on {topic}',
                        processed - expected,
                    )

    def next_grant(self, own_wake_ns: int | None, wall_s: float) -> int | None:
        """The instant to grant now, or None while the graph is not quiescent / not started."""
        if self.granted_ns is None:
            joined = set(self.members)
            if not self.expected <= joined or not self.members:
                return None
        blocker = self.blocker()
        if blocker is not None:
            self._note_blocked(wall_s)
            return None
        self._blocked_since_wall_s = self._surplus_since_wall_s = None
        wakes = [m.report.wake_ns for m in self.members.values() if m.report.wake_ns != NO_WAKE]
        if own_wake_ns is not None:
            wakes.append(own_wake_ns)
        floor = self.start_ns if self.granted_ns is None else self.granted_ns + 1
        if not wakes:
            return None
        return max(min(wakes), floor)

    def granted(self, instant_ns: int) -> None:
        """Record that `instant_ns` was granted (published on /clock)."""
        self.granted_ns = instant_ns
        self.grants += 1

    # ---- dead and hung participants ----------------------------------------------------------

    def _note_blocked(self, wall_s: float) -> None:
        if self._blocked_since_wall_s is None:
            self._blocked_since_wall_s = wall_s

    def check_grace(self, wall_s: float) -> list[Dropped]:
        """Drop members silent for grace_s while the graph waits; once one was dropped, absorb
        a surplus that lasts grace_s. Returns who was dropped now.

        Silence counts only while the coordinator watched: after a gap of more than grace_s / 2
        between two checks (its own process was not scheduled, on a loaded host) the reports
        sent meanwhile are still queued to it, so every member's silence starts again."""
        last, self._last_check_wall_s = self._last_check_wall_s, wall_s
        if last is not None and wall_s - last > self.grace_s / 2:
            for member in self.members.values():
                member.heard_wall_s = max(member.heard_wall_s, wall_s)
            self._surplus_since_wall_s = None
            return []
        if self._blocked_since_wall_s is None:
            return []
        dropped = []
        for name, member in sorted(self.members.items()):
            if wall_s - member.heard_wall_s >= self.grace_s:
                dropped.append(
                    self._retire(
                        name,
                        wall_s,
                        f'silent for {wall_s - member.heard_wall_s:.1f} s of wall time '
                        f'while the graph waited at {self.granted_ns} ns',
                    )
                )
        unbalanced = list(self._unbalanced())
        surplus = [(n, r, d) for n, r, d in unbalanced if d > 0]
        if self.dropped and surplus and len(surplus) == len(unbalanced):
            if self._surplus_since_wall_s is None:
                self._surplus_since_wall_s = wall_s
            elif wall_s - self._surplus_since_wall_s >= self.grace_s:
                for name, reason, extra in surplus:
                    topic = reason.rsplit(' on ', 1)[-1]
                    base = self.members[name].base_processed
                    base[topic] = base.get(topic, 0) + extra
                self._surplus_since_wall_s = None
        else:
            self._surplus_since_wall_s = None
        return [d for d in dropped if d is not None]

    def _retire(self, name: str, wall_s: float, reason: str) -> Dropped | None:
        del self.members[name]
        self.roster_version += 1
        if not reason:
            return None
        record = Dropped(name, -1 if self.granted_ns is None else self.granted_ns, reason)
        self.dropped.append(record)
        return record


@dataclass
class _Entry:
    due_ns: int
    order: int
    callback: Callable[[], None]
    period_ns: int = 0
    phase_ns: int = 0
    cancelled: bool = False


class Deadline:
    """Handle of a one-shot agenda entry."""

    def __init__(self, entry: _Entry) -> None:
        self._entry = entry

    def cancel(self) -> None:
        """It will not run."""
        self._entry.cancelled = True


class Agenda:
    """A participant's schedule in simulated time: periodic tasks and one-shot deadlines.

    Periodic tasks fall on whole multiples of their period (plus a phase), so every participant
    of a graph agrees on frame boundaries; tasks due at one instant run in the order they were
    registered, which keeps an instant's work deterministic.
    """

    def __init__(self) -> None:
        self._entries: list[_Entry] = []
        self._order = 0
        self._after_ns: int | None = None

    def every(self, period_ns: int, callback: Callable[[], None], phase_ns: int = 0) -> None:
        """Run `callback` at every k * period_ns + phase_ns (after the start instant)."""
        if period_ns <= 0 or not 0 <= phase_ns < period_ns:
            raise LockstepError(
                f'period {period_ns} ns / phase {phase_ns} ns: expected '
                'period > 0 and 0 <= phase < period'
            )
        entry = _Entry(0, self._next_order(), callback, period_ns, phase_ns)
        if self._after_ns is not None:
            entry.due_ns = self._first_due(entry, self._after_ns)
        self._entries.append(entry)

    def at(self, due_ns: int, callback: Callable[[], None], now_ns: int) -> Deadline:
        """Run `callback` once at `due_ns` (at least 1 ns after `now_ns`)."""
        entry = _Entry(max(int(due_ns), now_ns + 1), self._next_order(), callback)
        self._entries.append(entry)
        return Deadline(entry)

    def start(self, after_ns: int) -> None:
        """Schedule the periodic tasks from the first boundary after `after_ns` (-1: from 0)."""
        self._after_ns = after_ns
        for entry in self._entries:
            if entry.period_ns:
                entry.due_ns = self._first_due(entry, after_ns)

    @staticmethod
    def _first_due(entry: _Entry, after_ns: int) -> int:
        k = max(0, (after_ns - entry.phase_ns) // entry.period_ns + 1)
        return k * entry.period_ns + entry.phase_ns

    def _next_order(self) -> int:
        self._order += 1
        return self._order

    def next_wake_ns(self) -> int:
        """Earliest due instant (NO_WAKE when nothing is scheduled or not started)."""
        if self._after_ns is None:
            return NO_WAKE
        dues = [e.due_ns for e in self._entries if not e.cancelled]
        return min(dues) if dues else NO_WAKE

    def run_due(self, now_ns: int) -> int:
        """Run every task due at or before `now_ns` in order; returns how many ran."""
        if self._after_ns is None:
            return 0
        ran = 0
        while True:
            due = sorted(
                (e for e in self._entries if not e.cancelled and e.due_ns <= now_ns),
                key=lambda e: (e.due_ns, e.order),
            )
            if not due:
                return ran
            entry = due[0]
            if entry.period_ns:
                entry.due_ns = self._first_due(entry, now_ns)
            else:
                entry.cancelled = True
            self._entries = [e for e in self._entries if not e.cancelled or e.period_ns]
            entry.callback()
            ran += 1
