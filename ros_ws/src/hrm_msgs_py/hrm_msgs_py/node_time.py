"""A node's time: lockstep participant with use_sim_time, plain wall-clock timers without.

Every node of the rig schedules its work and publishes and subscribes its link topics through
one NodeTime, so the same node runs in either mode:

- **lockstep** (`use_sim_time:=true`): the node joins the sim clock's lockstep
  (hrm_msgs_py.lockstep). Periodic tasks and deadlines live in an Agenda and run when the clock
  grants their instant; every tracked message is placed in simulated time by its own stamp
  (a message stamped after the node's current instant waits for that grant); processed and
  published counts, the next wake-up and `busy` go to the clock in reports, coalesced into one
  per burst of callbacks (a 0 s steady timer, whose event queues behind the burst's; rclpy's
  events executor has no guard conditions). Nothing depends on wall time.
- **wall clock** (default): periodic tasks and deadlines are rclpy timers on the system clock,
  subscriptions and publishers are plain; late answers are late.

Tracked topics are topics.LOCKSTEP_TRACKED_TOPICS; every other topic is used directly.
"""

from __future__ import annotations

import queue
import secrets
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt8MultiArray, UInt32MultiArray

from hrm_msgs_py.conversions import (
    datagram_stamp_ns,
    datagram_stamp_of_cdr,
    header_stamp_ns,
    header_stamp_of_cdr,
    segment_source_of_cdr,
    segment_stamp_ns,
    segment_stamp_of_cdr,
    topic_qos,
)
from hrm_msgs_py.lockstep import NO_WAKE, Agenda, LockstepError, Report, roster_from_json
from hrm_msgs_py.topics import (
    CLOCK_TOPIC,
    LOCKSTEP_REPORT_TOPIC,
    LOCKSTEP_ROSTER_TOPIC,
    LOCKSTEP_TRACKED_TOPICS,
)

HEARTBEAT_S = 0.25
"""Wall period of join requests and heartbeats (the clock's grace period is far longer)."""
JOIN_SETTLE_S = 0.5
"""Wall seconds between making the endpoints and asking to join."""
CALL_POLL_S = 0.005
"""Wall period at which work handed over by other threads is picked up."""
LEAVE_ACK_TIMEOUT_S = 2.0
"""How long a leaving node waits, in all, for its readers to acknowledge its last messages
[s, wall]."""

_STAMPS: dict[type, tuple[Callable[[Any], int | None], Callable[[bytes], int | None]]] = {
    UInt32MultiArray: (segment_stamp_ns, segment_stamp_of_cdr),
    UInt8MultiArray: (datagram_stamp_ns, datagram_stamp_of_cdr),
    JointState: (header_stamp_ns, header_stamp_of_cdr),
}


BUS_SOURCES = ('bc', 'rt')


def _bus_source(msg: UInt32MultiArray) -> str | None:
    dims = msg.layout.dim
    return dims[0].label if dims else None


def channel_key(topic: str, source: str | None) -> str:
    """What the lockstep counts a message under: the topic, and on a bus topic the source
    terminal kind too ('/hrm/joint_bus/a#rt'), so a terminal that ignores the other terminals'
    answers is not waited for on them."""
    return topic if source is None else f'{topic}#{source}'


def tracked_qos(topic: str) -> QoSProfile:
    """The topic's QoS, transient local: every message the lockstep counts must arrive, also
    one published before the endpoints matched (a node joining, a slow discovery); what was
    stamped before a node joined it ignores. A volatile `ros2 topic echo` still matches."""
    qos = topic_qos(topic)
    qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


def graph_qos(topic: str, lockstep: bool) -> QoSProfile:
    """The QoS the rig's writers give `topic`: a tracked topic's in lockstep, else the topic's.
    A reader outside the lockstep asks for the same to match them, and in lockstep also gets
    what was sent before it matched."""
    return (
        tracked_qos(topic) if lockstep and topic in LOCKSTEP_TRACKED_TOPICS else topic_qos(topic)
    )


def _remaining(deadline_s: float) -> Duration:
    return Duration(nanoseconds=max(0, round((deadline_s - time.monotonic()) * 1e9)))


class _TrackedPublisher:
    """A publisher whose messages the lockstep counts."""

    def __init__(self, owner: NodeTime, publisher: Any, topic: str, bus: bool) -> None:
        self._owner, self._publisher, self.topic, self._bus = owner, publisher, topic, bus

    def publish(self, msg: Any) -> None:
        self._publisher.publish(msg)
        self._owner._published[
            channel_key(self.topic, _bus_source(msg) if self._bus else None)
        ] += 1
        self._owner._changed()

    def get_subscription_count(self) -> int:
        return self._publisher.get_subscription_count()


class SingleDeadline:
    """One pending deadline that follows a moving target (a bus controller's earliest open
    transfer): `follow(t)` reschedules it, `follow(None)` cancels it."""

    def __init__(self, node_time: NodeTime, callback: Callable[[], None]) -> None:
        self._node_time, self._callback = node_time, callback
        self._pending: tuple[float, Callable[[], None]] | None = None

    def follow(self, time_s: float | None) -> None:
        if self._pending is not None and self._pending[0] == time_s:
            return
        if self._pending is not None:
            self._pending[1]()
            self._pending = None
        if time_s is not None:
            self._pending = (time_s, self._node_time.at(time_s, self._fire))

    def _fire(self) -> None:
        self._pending = None
        self._callback()


class NodeTime:
    """Scheduling, 'now' and tracked link endpoints of one node (see the module docstring)."""

    def __init__(
        self, node: Node, manual_report: bool = False, thread_calls: bool = False
    ) -> None:
        self.node = node
        self.lockstep = bool(node.get_parameter('use_sim_time').value)
        self.name = node.get_name()
        self.incarnation = secrets.token_hex(6)
        self.manual_report = manual_report
        self.busy = False
        self.admitted = False
        self._agenda = Agenda()
        self._now_ns = -1
        self._after_ns = -1
        self._latest_grant_ns = -1
        self._published: Counter[str] = Counter()
        self._tracked_publishers: list[Any] = []
        self._processed: Counter[str] = Counter()
        self._subscribed: Counter[str] = Counter()
        self._early: list[tuple[int, str, int, Callable[[Any], None], Any]] = []
        self._arrivals = 0
        self.late_messages = 0  # tracked messages stamped before the instant they arrived at
        self._instant_hooks: list[Callable[[], None]] = []
        self._admission_hooks: list[Callable[[int], None]] = []
        self._dirty = False
        self._reported_wake = NO_WAKE
        self._seq = 0
        self._last_report: Report | None = None
        self._created_wall_s = time.monotonic()
        self._calls: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        if thread_calls:
            node.create_timer(CALL_POLL_S, self._run_calls, clock=self._steady)
        if not self.lockstep:
            return
        self._report_pub = node.create_publisher(
            String, LOCKSTEP_REPORT_TOPIC, topic_qos(LOCKSTEP_REPORT_TOPIC)
        )
        node.create_subscription(ClockMsg, CLOCK_TOPIC, self._on_clock, topic_qos(CLOCK_TOPIC))
        # One /clock subscription per node, not two: the grants also set the node's ROS clock
        # (rclpy's time source would otherwise take every /clock message once more).
        self._time_source = node._time_source
        if self._time_source._clock_sub is not None:
            node.destroy_subscription(self._time_source._clock_sub)
            self._time_source._clock_sub = None
        node.create_subscription(
            String, LOCKSTEP_ROSTER_TOPIC, self._on_roster, topic_qos(LOCKSTEP_ROSTER_TOPIC)
        )
        self._report_timer = node.create_timer(0.0, self._on_report_timer, clock=self._steady)
        self._report_timer.cancel()
        node.create_timer(HEARTBEAT_S, self._on_heartbeat, clock=self._steady)

    # ---- time and scheduling -----------------------------------------------------------------

    def now_ns(self) -> int:
        """The current instant (lockstep) or the node clock (wall) [ns]."""
        if self.lockstep:
            return max(self._now_ns, 0)
        return self.node.get_clock().now().nanoseconds

    def past_joining_instant(self) -> bool:
        """Admitted, and granted an instant after the one it joined after. Before the start,
        that first instant comes only once every participant the clock starts with is admitted
        and has answered its admission: what this node sends then reaches them all."""
        return self.admitted and self._now_ns > self._after_ns

    def now_s(self) -> float:
        """The current instant [s]."""
        return self.now_ns() * 1e-9

    def now(self) -> Time:
        """The current instant as an rclpy Time (`.to_msg()` for a header stamp)."""
        return Time(nanoseconds=self.now_ns())

    def every(self, period_s: float, callback: Callable[[], None], phase_s: float = 0.0) -> None:
        """Run `callback` every `period_s` (lockstep: on k * period + phase of simulated time)."""
        if self.lockstep:
            self._agenda.every(round(period_s * 1e9), callback, round(phase_s * 1e9))
        else:
            self.node.create_timer(period_s, callback)

    def at(self, time_s: float, callback: Callable[[], None]) -> Callable[[], None]:
        """Run `callback` once at `time_s`; returns a function that cancels it."""
        if self.lockstep:
            handle = self._agenda.at(round(time_s * 1e9), callback, self.now_ns())
            self._changed()
            return handle.cancel
        timer = None

        def fire() -> None:
            timer.cancel()
            self.node.destroy_timer(timer)
            callback()

        timer = self.node.create_timer(max(time_s - self.now_s(), 1e-6), fire)

        def cancel() -> None:
            if not timer.is_canceled():
                timer.cancel()
                self.node.destroy_timer(timer)

        return cancel

    def on_instant(self, hook: Callable[[], None]) -> None:
        """Call `hook` at every granted instant, before that instant's tasks (lockstep only)."""
        self._instant_hooks.append(hook)

    def on_admitted(self, hook: Callable[[int], None]) -> None:
        """Call `hook(after_ns)` when the clock admits this node (lockstep only): it acts from
        the first instant after `after_ns`."""
        self._admission_hooks.append(hook)

    def call_soon_threadsafe(self, callback: Callable[[], None]) -> None:
        """Run `callback` on the executor thread within CALL_POLL_S (from any thread; needs
        thread_calls=True)."""
        self._calls.put(callback)

    def set_busy(self, busy: bool) -> None:
        """While busy the clock does not advance (work that must finish within this instant)."""
        if busy != self.busy:
            self.busy = busy
            self._changed(force=True)

    # ---- tracked endpoints -------------------------------------------------------------------

    def publisher(self, msg_type: type, topic: str) -> Any:
        """A publisher on `topic` (counted when the topic is tracked and the node in lockstep)."""
        publisher = self.node.create_publisher(msg_type, topic, graph_qos(topic, self.lockstep))
        if not (self.lockstep and topic in LOCKSTEP_TRACKED_TOPICS):
            return publisher
        self._tracked_publishers.append(publisher)
        return _TrackedPublisher(self, publisher, topic, msg_type is UInt32MultiArray)

    def subscription(
        self,
        msg_type: type,
        topic: str,
        callback: Callable[[Any], None],
        raw: bool = False,
        sources: tuple[str, ...] = BUS_SOURCES,
        **kwargs: Any,
    ) -> Any:
        """A subscription to `topic`; in lockstep a tracked topic's messages are placed in
        simulated time by their stamps and counted when processed. On a bus topic only the
        segments from `sources` ('bc', 'rt') reach the callback (in lockstep; on the wall clock
        the callback sees everything)."""
        if not (self.lockstep and topic in LOCKSTEP_TRACKED_TOPICS):
            return self.node.create_subscription(
                msg_type, topic, callback, topic_qos(topic), raw=raw, **kwargs
            )
        stamp_of = _STAMPS[msg_type][1 if raw else 0]
        bus = msg_type is UInt32MultiArray
        source_of = (segment_source_of_cdr if raw else _bus_source) if bus else None
        for source in sources if bus else (None,):
            self._subscribed[channel_key(topic, source)] += 1

        def on_message(msg: Any) -> None:
            source = None
            if source_of is not None:
                source = source_of(msg)
                if source is not None and source not in sources:
                    return
            self._on_tracked(channel_key(topic, source), stamp_of(msg), callback, msg)

        subscription = self.node.create_subscription(
            msg_type, topic, on_message, tracked_qos(topic), raw=raw, **kwargs
        )
        return subscription

    def _on_tracked(
        self, key: str, stamp_ns: int | None, callback: Callable[[Any], None], msg: Any
    ) -> None:
        if not self.admitted:
            return
        if stamp_ns is not None and stamp_ns <= self._after_ns:
            return  # sent before this node joined: not counted for it
        if stamp_ns is None:
            callback(msg)  # no participant sends that (foreign or malformed): handled, uncounted
            return
        if stamp_ns < self._now_ns:
            # Sent from outside an instant (a command typed while the clock ran on): the
            # sender counted it, so it is counted here too, at this node's instant, or the
            # clock would wait for it forever.
            self.late_messages += 1
            self.node.get_logger().warning(
                f'{key}: a message stamped {stamp_ns} ns arrived at instant {self._now_ns} ns '
                f'(its sender published it outside an instant): handled now',
                throttle_duration_sec=5.0,
            )
        if stamp_ns > self._now_ns:
            self._arrivals += 1
            self._early.append((stamp_ns, key, self._arrivals, callback, msg))
            return
        callback(msg)
        self._processed[key] += 1
        self._changed()

    # ---- lockstep protocol -------------------------------------------------------------------

    def _on_clock(self, msg: ClockMsg) -> None:
        self._time_source.clock_callback(msg)
        grant_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self._latest_grant_ns = max(self._latest_grant_ns, grant_ns)
        if self.admitted and grant_ns > self._now_ns:
            self._process_grant(grant_ns)

    def _process_grant(self, grant_ns: int) -> None:
        self._now_ns = grant_ns
        for hook in self._instant_hooks:
            hook()
        ran = self._agenda.run_due(grant_ns)
        due = sorted((e for e in self._early if e[0] <= grant_ns), key=lambda e: e[:3])
        if due:
            self._early = [e for e in self._early if e[0] > grant_ns]
            for _, key, _, callback, msg in due:
                callback(msg)
                self._processed[key] += 1
        if ran or due or (self._reported_wake != NO_WAKE and self._reported_wake <= grant_ns):
            self._changed(force=True)

    def _on_roster(self, msg: String) -> None:
        try:
            roster = roster_from_json(msg.data)
        except LockstepError as error:
            self.node.get_logger().warning(str(error))
            return
        entry = roster.get(self.name)
        mine = entry is not None and entry[0] == self.incarnation
        if mine and not self.admitted:
            self.admitted = True
            self._after_ns = self._now_ns = entry[1]
            self._agenda.start(entry[1])
            for hook in self._admission_hooks:
                hook(entry[1])
            self.node.get_logger().info(
                f'joined the lockstep after {entry[1] * 1e-9:.6f} s simulated'
            )
            self._changed(force=True)
            if self._latest_grant_ns > self._now_ns:
                self._process_grant(self._latest_grant_ns)
        elif not mine and self.admitted:
            self.admitted = False
            self._last_report = None
            self._early.clear()
            self.node.get_logger().error('dropped from the lockstep by the clock: rejoining')

    def _settled(self) -> bool:
        """Long enough since the endpoints were made for DDS to have matched them with the
        running graph's (a join before that could lose the first messages between them).
        Graph counts cannot tell: endpoints of a process killed a moment ago stay in the graph
        for the DDS lease time, and never match."""
        return time.monotonic() - self._created_wall_s >= JOIN_SETTLE_S

    def _on_heartbeat(self) -> None:
        """Liveness for the clock's grace period: the last report again (a join request while
        not admitted, or while a manual reporter has not reported yet)."""
        if self.admitted and self._last_report is not None:
            self._seq += 1
            report = replace(self._last_report, seq=self._seq)
            self._report_pub.publish(String(data=report.to_json()))
        elif self.admitted or self._settled():
            self._send_report(phase='join')

    def _changed(self, force: bool = False) -> None:
        if not self.lockstep:
            return
        if force or not self._dirty:
            self._dirty = True
            if not self.manual_report:
                self._report_timer.reset()

    def flush(self) -> None:
        """Send the pending report (nodes with manual_report call this before they block)."""
        self._send_report_if_dirty()

    def _on_report_timer(self) -> None:
        self._report_timer.cancel()
        self._send_report_if_dirty()

    def _send_report_if_dirty(self) -> None:
        if self._dirty and self.admitted:
            self._send_report()

    def _send_report(self, phase: str = 'run') -> None:
        self._seq += 1
        wake = self._agenda.next_wake_ns()
        early = min((e[0] for e in self._early), default=NO_WAKE)
        if early != NO_WAKE and (wake == NO_WAKE or early < wake):
            wake = early
        if phase == 'run':  # a join request or a leave reports no work done
            self._dirty = False
            self._reported_wake = wake
        report = Report(
            self.name,
            self.incarnation,
            self._seq,
            phase,
            self._now_ns,
            wake,
            self.busy,
            dict(self._published),
            dict(self._processed),
            dict(self._subscribed),
        )
        if phase == 'run':
            self._last_report = report
        self._report_pub.publish(String(data=report.to_json()))

    def _run_calls(self) -> None:
        while not self._calls.empty() and self.node.context.ok():  # none after shutdown
            self._calls.get()()

    def close(self) -> None:
        """Leave the lockstep (the clock stops waiting for this node at once), once the readers
        have every counted message: the last ones of a process that exits right after sending
        would otherwise be lost with it, and the clock would wait for them for ever."""
        if self.lockstep and self.admitted:
            deadline_s = time.monotonic() + LEAVE_ACK_TIMEOUT_S  # in all: teardowns are quick
            for publisher in self._tracked_publishers:
                publisher.wait_for_all_acked(_remaining(deadline_s))
            self._send_report(phase='leave')
            self._report_pub.wait_for_all_acked(_remaining(deadline_s))
            self.admitted = False
