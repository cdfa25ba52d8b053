"""Operator console (`ros2 run hrm_console console <command> ...`, node /operator_console).

The node is the console's end of the UDP link to the notebook: it signs every operator datagram
with the HMAC key, collects ACK/NAK/STATUS datagrams and the measured /joint_states. `main` runs
one command (see console_core; `run` is a console_session.RunSession that the node feeds) by
spinning the node until the answer it waits for arrives; all waits are in wall time and bounded
(--timeout, --real-time-timeout), callbacks only store.

With use_sim_time the console is a lockstep participant that reports by hand: it tells the clock
it is done with an instant only when it waits for an answer again, so what it sends in reaction
to a status (START after READY) goes out in the instant that status came in, in every run.

The first answer (ACK/NAK) to a sequence is the answer: a second one comes from a duplicate on
the link (the notebook NAKs a command it received twice as a replay). A STATUS is kept only when
newer than the latest kept. Faults can be injected on the incoming link (`link_fault_*`
parameters, hrm_msgs_py.link_faults_node); /diagnostics every DIAGNOSTICS_PERIOD_S of wall time
counts what came in and what the checks refused.

Operator deadman: `console run` sends a HEARTBEAT for its task every `heartbeat_period_s`
(parameter, default 0.25 s; simulated time with use_sim_time, on the instants START + k * period,
so a lockstep run stays the same run; 0 sends none) from the START until the task ends. The
notebook pauses the task (the arm holds) when they stop for its `operator_timeout_s`: a console
killed mid-task leaves the arm holding, and `console resume --task ID` from another console goes
on. Heartbeats are not ACKed; a NAK of one (a duplicate on the link, a refused tag) is counted
(`heartbeat_naks`) and otherwise ignored.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_console.console_core import (
    ConsoleError,
    ExitCode,
    command_payload,
    format_status,
    key_path,
    needs_task_id,
    parse_args,
    task_payloads,
)
from hrm_console.console_session import (
    Line,
    RunLimits,
    RunningTime,
    RunSession,
    RunSummary,
    SilenceWatch,
    task_id_for,
)
from hrm_console.parameters import INCOMING_LINKS, OPERATOR_CONSOLE
from hrm_msgs_py.conversions import (
    datagram_from_msg,
    datagram_to_msg,
    header_stamp_s,
    segment_stamp_ns,
    segments_from_msg,
    topic_qos,
)
from hrm_msgs_py.diagnostics import (
    OK,
    UDP_LINK_FROM_NOTEBOOK_STATUS,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.errors import ConfigError, KeyFileError, LinkError
from hrm_msgs_py.joint_bus_watch import track_commands
from hrm_msgs_py.link_faults_node import LinkFaultParameters
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.node_main import (
    RigNode,
    leave_lockstep,
    make_executor,
    reject_unknown_parameters,
)
from hrm_msgs_py.node_parameters import LINK_FAULT_PARAMETERS
from hrm_msgs_py.node_time import NodeTime, tracked_qos
from hrm_msgs_py.protocol.udp import Ack, Heartbeat, MessageType, Nak, Payload, Start, Status, Stop
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    JOINT_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
)
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram, load_key, session_sender_id

DIAGNOSTICS_PERIOD_S = 1.0
"""Wall period of the console's /diagnostics (a command-line client: not part of the run)."""
PROBE_MATCH_TIMEOUT_S = 10.0
"""Wall seconds the response probe may take to match every joint-bus publisher."""


class OperatorConsoleNode(RigNode):
    """The console's link endpoint: signed commands out, answers and joint states in."""

    def __init__(
        self,
        key: bytes,
        node_name: str = 'operator_console',
        manual_report: bool = True,
        **node_kwargs: object,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self.node_time = NodeTime(self, manual_report=manual_report)
        self.link_faults = LinkFaultParameters(self, INCOMING_LINKS)
        values = declare(self, OPERATOR_CONSOLE.without(LINK_FAULT_PARAMETERS))
        self.heartbeat_period_s = values['heartbeat_period_s']
        self._writer = DatagramWriter(key=key)
        self.node_time.on_admitted(self._on_admitted)
        self.admitted_after_ns: int | None = None
        self._pub = self.node_time.publisher(UInt8MultiArray, UDP_CONSOLE_TO_NOTEBOOK)
        self.node_time.subscription(
            UInt8MultiArray,
            UDP_NOTEBOOK_TO_CONSOLE,
            self.link_faults.wrap(UDP_NOTEBOOK_TO_CONSOLE, self._on_datagram),
        )
        self.node_time.subscription(JointState, JOINT_STATES_TOPIC, self._on_joint_state)
        # The response probe: a passive listener on the joint buses (not a lockstep subscription:
        # it changes nothing in the run) for the first joint command after an instruction. It is
        # transient local like the buses' writers: a writer may match it only after START's
        # command is sent (matched from this side is not matched from the writer's), and then
        # hands it over from its history.
        for bus in Bus:
            self.create_subscription(
                UInt32MultiArray,
                JOINT_BUS_TOPIC[bus],
                self._on_joint_bus,
                tracked_qos(JOINT_BUS_TOPIC[bus]),
            )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self.create_timer(
            DIAGNOSTICS_PERIOD_S,
            self._on_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self.replies: dict[int, Ack | Nak] = {}
        self.status: Status | None = None
        self.status_count = 0
        self.session: RunSession | None = None  # `console run`: fed what comes in
        self.q_rad: list[float] | None = None
        self.bad_datagrams = 0
        self.link_errors: Counter[str] = Counter()  # error class -> datagrams refused
        self.duplicate_replies = 0  # a second answer to one sequence
        self.duplicate_statuses = 0  # a STATUS with the sequence of the latest kept one
        self.out_of_order_statuses = 0  # ... with an older sequence (overtaken on the link)
        self._status_sequence: tuple[int, int] | None = None  # (sender id, sequence) kept
        self.heartbeats_sent = 0
        self.heartbeat_naks = 0  # NAKs of heartbeats: counted, not kept as answers
        self._cancel_heartbeat: Callable[[], None] | None = None

    def link_ready(self) -> bool:
        """Both directions of the UDP link have a peer and, in lockstep, the console may send:
        past its joining instant. In a running graph, what the others send at that instant
        counts as sent before the console joined, so an answer to a command sent then would
        never be counted for it and the clock would wait forever. Before the start, a command
        sent before the first instant could reach a notebook not yet admitted, which drops it
        (seen under load: the task was never loaded)."""
        if not (
            self._pub.get_subscription_count() > 0
            and self.count_publishers(UDP_NOTEBOOK_TO_CONSOLE) > 0
        ):
            return False
        if not self.node_time.lockstep or self.node_time.past_joining_instant():
            return True
        if self.node_time.admitted:
            self.node_time.flush()  # done with the joining instant: the clock may go on
        return False

    def _on_admitted(self, after_ns: int) -> None:
        self.admitted_after_ns = after_ns
        self._writer.sender_id = session_sender_id(self.get_name(), after_ns)

    def send(self, payload: Payload) -> int:
        """Sign and send one operator datagram; returns its sequence number."""
        stamp_ns = self.node_time.now_ns()
        self._pub.publish(datagram_to_msg(self._writer.encode(payload, stamp_ns)))
        return self._writer.last_sequence

    def start_heartbeat(self, task_id: int) -> None:
        """Send HEARTBEAT(task_id) at now + k * heartbeat_period_s (k = 1, 2, ...) until
        stop_heartbeat(); NodeTime deadlines, so in lockstep on simulated instants."""
        self.stop_heartbeat()
        period_ns = round(self.heartbeat_period_s * 1e9)
        if period_ns <= 0:
            return
        start_ns = self.node_time.now_ns()

        def schedule(k: int) -> None:
            self._cancel_heartbeat = self.node_time.at(
                (start_ns + k * period_ns) * 1e-9, lambda: beat(k)
            )

        def beat(k: int) -> None:
            self.send(Heartbeat(task_id))
            self.heartbeats_sent += 1
            schedule(k + 1)

        schedule(1)

    def stop_heartbeat(self) -> None:
        """Send no more heartbeats."""
        if self._cancel_heartbeat is not None:
            self._cancel_heartbeat()
            self._cancel_heartbeat = None

    def _on_datagram(self, msg: UInt8MultiArray) -> None:
        try:
            datagram = decode_datagram(datagram_from_msg(msg), verify_tag=False)
        except LinkError as error:
            self.bad_datagrams += 1
            self.link_errors[type(error).__name__] += 1
            self.get_logger().warning(f'dropped a bad datagram from the notebook: {error}')
            return
        payload = datagram.payload
        if isinstance(payload, Status):
            kept = self._status_sequence
            if (
                kept is not None
                and kept[0] == datagram.sender_id
                and (datagram.sequence <= kept[1])
            ):
                if datagram.sequence == kept[1]:
                    self.duplicate_statuses += 1
                else:
                    self.out_of_order_statuses += 1
                return
            self._status_sequence = (datagram.sender_id, datagram.sequence)
        if isinstance(payload, Nak) and payload.refused_type == MessageType.HEARTBEAT:
            self.heartbeat_naks += 1
        elif isinstance(payload, Ack | Nak):
            if payload.sequence in self.replies:
                self.duplicate_replies += 1
            else:
                self.replies[payload.sequence] = payload
        elif isinstance(payload, Status):
            self.status = payload
            self.status_count += 1
            if self.session is not None:
                self.session.on_status(payload, datagram.stamp_ns * 1e-9)

    def _on_joint_state(self, msg: JointState) -> None:
        self.q_rad = list(msg.position)
        if self.session is not None:
            self.session.on_joint_state(
                header_stamp_s(msg), self.now_sim_s(), msg.position, msg.velocity, time.monotonic()
            )

    def _on_joint_bus(self, msg: UInt32MultiArray) -> None:
        if self.session is None or not self.session.awaits_first_command:
            return
        try:
            stamp_ns = segment_stamp_ns(msg)
            commands = track_commands(segments_from_msg(msg))
        except LinkError:
            return
        if commands:
            stamp_s = self.now_sim_s() if stamp_ns is None else stamp_ns * 1e-9
            self.session.on_joint_command(stamp_s, time.monotonic())

    def now_sim_s(self) -> float:
        """The current instant (lockstep) or the node clock [s]."""
        return self.node_time.now_s()

    def _on_diagnostics(self) -> None:
        """The incoming link: what came, what the checks refused, the injected faults."""
        injected = self.link_faults.active
        refused = (
            self.bad_datagrams
            + self.duplicate_replies
            + self.duplicate_statuses
            + self.out_of_order_statuses
        )
        values: dict[str, object] = {
            'statuses': self.status_count,
            'replies': len(self.replies),
            'bad_datagrams': self.bad_datagrams,
            'duplicate_replies': self.duplicate_replies,
            'duplicate_statuses': self.duplicate_statuses,
            'out_of_order_statuses': self.out_of_order_statuses,
            'heartbeats_sent': self.heartbeats_sent,
            'heartbeat_naks': self.heartbeat_naks,
            **{f'bad:{name}': count for name, count in sorted(self.link_errors.items())},
            **self.link_faults.diagnostics(),
        }
        status = diagnostic_status(
            status_name(self.get_name(), UDP_LINK_FROM_NOTEBOOK_STATUS),
            'console',
            WARN if injected else OK,
            f'{refused} datagrams refused' + (' (link faults injected)' if injected else ''),
            values,
        )
        self._diagnostics_pub.publish(diagnostic_array(self.node_time.now().to_msg(), [status]))


CLOCK_NODE = 'sim_clock'
PAUSE_RETRY_S = 1.0  # wall seconds between two requests to pause the clock (idempotent)


class ConsoleRunner:
    """Runs one console command on the node; every wait is bounded in wall time."""

    def __init__(self, node: OperatorConsoleNode, timeout_s: float) -> None:
        self.node = node
        self.timeout_s = timeout_s
        self.executor = make_executor()
        self.executor.add_node(node)
        self._clock_client: AsyncParameterClient | None = None

    def spin_until(
        self,
        done: Callable[[], bool],
        timeout_s: float,
        watch_notebook: bool = False,
        report: bool = True,
        running: bool = False,
    ) -> bool:
        """Spin until done() or the timeout; returns done(). The timeout is wall time, or with
        `running` the RunningTime of an answer from the graph. With `watch_notebook`, a
        notebook silent (no STATUS) for the answer timeout ends the wait with NO_ANSWER. With
        `report`, the lockstep clock hears before each wait that this instant's work is done."""
        node, lockstep = self.node, self.node.node_time.lockstep
        deadline = time.monotonic() + timeout_s
        instant_ns = node.node_time.now_ns()
        watch = SilenceWatch(
            self.timeout_s, lockstep, node.status_count, time.monotonic(), instant_ns
        )
        waited = RunningTime(lockstep, time.monotonic(), instant_ns)
        while not done():
            left = deadline - time.monotonic()
            if running:
                left = timeout_s - waited.update(time.monotonic(), node.node_time.now_ns())
            if left <= 0.0:
                return False
            if watch_notebook and watch.silent(
                node.status_count, time.monotonic(), node.node_time.now_ns()
            ):
                raise watch.error()
            if report:
                self.node.node_time.flush()
            self.executor.spin_once(timeout_sec=max(min(left, 0.05), 0.0))
        return True

    def connect(self) -> None:
        """Wait until the notebook is on both directions of the link."""
        if not self.spin_until(self.node.link_ready, self.timeout_s, report=False):
            raise ConsoleError(
                f'no notebook on {UDP_CONSOLE_TO_NOTEBOOK} / '
                f'{UDP_NOTEBOOK_TO_CONSOLE} within {self.timeout_s:g} s'
                + (
                    ' (or not admitted by the lockstep clock)'
                    if self.node.node_time.lockstep
                    else ''
                ),
                ExitCode.NO_ANSWER,
            )
        end = time.monotonic() + 0.3  # let the peer's side of the match settle too
        self.spin_until(lambda: time.monotonic() >= end, 1.0, report=False)

    def prepare_clock_pause(self) -> None:
        """Create the clock's parameter client now, long before the pause: its reply reader
        must be discovered by the clock's service first, or the reply is dropped (rmw: "failed
        to send response"); over a lossy link between hosts that takes a while."""
        self._clock_client = AsyncParameterClient(self.node, CLOCK_NODE)

    def pause_clock(self) -> None:
        """Pause the lockstep clock (parameter `paused` of /sim_clock) before this instant's
        work is reported: simulated time then stops at the current instant. The request is
        idempotent and sent again every PAUSE_RETRY_S until answered (a reply can still be
        lost while its path is being matched)."""
        client = self._clock_client or AsyncParameterClient(self.node, CLOCK_NODE)
        if not client.wait_for_services(timeout_sec=self.timeout_s):
            raise ConsoleError(f'no parameter service of /{CLOCK_NODE}', ExitCode.NO_ANSWER)
        deadline = time.monotonic() + self.timeout_s
        while True:
            future = client.set_parameters([Parameter('paused', value=True)])
            left = deadline - time.monotonic()
            if self.spin_until(future.done, max(min(PAUSE_RETRY_S, left), 0.0), report=False):
                return
            if left <= PAUSE_RETRY_S:
                raise ConsoleError(f'/{CLOCK_NODE} did not pause', ExitCode.NO_ANSWER)

    def command(self, payload: Payload) -> Ack:
        """Send a command and wait for its ACK; a NAK raises REFUSED with the rig's reason."""
        sequence = self.node.send(payload)
        if not self.spin_until(
            lambda: sequence in self.node.replies, self.timeout_s, running=True
        ):
            raise ConsoleError(
                f'no answer to {type(payload).TYPE.name} (sequence {sequence}) '
                f'within {self.timeout_s:g} s',
                ExitCode.NO_ANSWER,
            )
        reply = self.node.replies[sequence]  # kept: a late second answer is a duplicate
        if isinstance(reply, Nak):
            reason = reply.reason.removeprefix('refused: ')
            raise ConsoleError(
                f'the rig refused {type(payload).TYPE.name}: {reason}', ExitCode.REFUSED
            )
        return reply

    def current_status(self) -> Status:
        """Wait for the next STATUS from the notebook."""
        count = self.node.status_count
        if not self.spin_until(
            lambda: self.node.status_count > count, self.timeout_s, running=True
        ):
            raise ConsoleError(
                f'no STATUS from the notebook within {self.timeout_s:g} s', ExitCode.NO_ANSWER
            )
        assert self.node.status is not None
        return self.node.status


def _print_err(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _show(line: Line) -> None:
    if line.stream == 'bar':
        sys.stderr.write(line.text)
        sys.stderr.flush()
    else:
        print(line.text, file=sys.stderr if line.stream == 'err' else sys.stdout, flush=True)


def run_task(
    runner: ConsoleRunner, args: argparse.Namespace, scenario_text: str
) -> tuple[ExitCode, RunSummary]:
    """`console run`: load, wait for READY, START, follow the status to a final state; the
    RunSession decides, this wires it to the node and the waits."""
    node = runner.node
    task_id = args.task_id or task_id_for(scenario_text, node.admitted_after_ns)
    limits = RunLimits(
        args.real_time_timeout, args.timeout, args.print_period, sys.stderr.isatty()
    )
    session = RunSession(
        task_id, limits, node.node_time.lockstep, time.monotonic(), node.now_sim_s(), node.q_rad
    )
    node.session = session
    for chunk in task_payloads(task_id, scenario_text):
        runner.command(chunk)
    _show(session.planning_line(args.scenario))
    if not runner.spin_until(
        session.settled, session.wall_left_s(time.monotonic()), watch_notebook=True
    ):
        raise ConsoleError(f'task {task_id} not READY within the run timeout', ExitCode.NO_ANSWER)
    if session.finished():
        code, line = session.ended_before_start()
        _show(line)
        return code, session.summary
    started = session.start(
        time.monotonic(), time.time(), node.now_sim_s(), node.node_time.now_ns()
    )
    runner.command(Start(task_id))
    node.start_heartbeat(task_id)
    _show(started)
    try:
        while True:
            # Ends without reporting the final STATUS to the clock: the clock cannot move on
            # before pause_clock() below.
            runner.spin_until(session.finished, 0.05)
            tick = session.tick(time.monotonic(), node.node_time.now_ns())
            for line in tick.lines:
                _show(line)
            if tick.send is not None:
                node.send(tick.send)
            if tick.error is not None:
                raise tick.error
            if tick.over:
                break
    except KeyboardInterrupt:
        node.send(Stop(task_id))
        runner.spin_until(lambda: False, 0.2)
        raise
    finally:
        node.stop_heartbeat()
        if limits.tty:
            sys.stderr.write('\n')
    ended_wall_s = time.monotonic()
    if args.pause_clock_at_end and node.node_time.lockstep:
        runner.pause_clock()
    code, line = session.result(ended_wall_s)
    _show(line)
    return code, session.summary


def execute(args: argparse.Namespace, node: OperatorConsoleNode) -> ExitCode:
    """Run the parsed command; ConsoleError carries failures."""
    runner = ConsoleRunner(node, args.timeout)
    if args.command == 'run':
        try:
            text = args.scenario.read_text(encoding='utf-8')
        except (OSError, UnicodeDecodeError) as error:
            raise ConsoleError(
                f'cannot read scenario {args.scenario}: {error}', ExitCode.USAGE
            ) from None
        runner.connect()
        if args.pause_clock_at_end and node.node_time.lockstep:
            runner.prepare_clock_pause()
        code, summary = ExitCode.NO_ANSWER, None
        try:
            code, summary = run_task(runner, args, text)
        finally:
            if args.summary_json is not None and summary is not None:
                summary.exit_code = int(code)
                args.summary_json.write_text(json.dumps(asdict(summary), indent=2) + '\n')
        return code
    runner.connect()
    if args.command == 'status':
        print(format_status(runner.current_status(), node.q_rad), flush=True)
        return ExitCode.OK
    task_id = 0
    if needs_task_id(args):
        task_id = args.task if args.task is not None else runner.current_status().task_id
    payload = command_payload(args, task_id)
    runner.command(payload)
    print(
        f'{type(payload).TYPE.name} accepted' + (f' (task {task_id})' if task_id else ''),
        flush=True,
    )
    return ExitCode.OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_console console <command> ...`."""
    argv = list(sys.argv if argv is None else argv)
    try:
        args = parse_args(remove_ros_args(argv)[1:])
    except ConsoleError as error:
        _print_err(f'console: {error}')
        return int(error.exit_code)
    path = key_path(args.key_file, os.environ)
    try:
        key = load_key(path)
    except KeyFileError as error:
        _print_err(f'console: operator key: {error}')
        return int(ExitCode.USAGE)
    rclpy.init(args=argv)
    node = None
    try:
        node = OperatorConsoleNode(key)
        reject_unknown_parameters(node)
        return int(execute(args, node))
    except ConsoleError as error:
        _print_err(f'console: {error}')
        return int(error.exit_code)
    except (ConfigError, InvalidParameterValueException) as error:
        _print_err(f'console: bad parameter: {error}')
        return int(ExitCode.USAGE)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        if node is not None:
            leave_lockstep(node)
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
