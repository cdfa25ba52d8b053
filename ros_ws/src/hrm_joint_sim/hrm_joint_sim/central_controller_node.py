"""Central controller node (`ros2 run hrm_joint_sim central_controller`).

Bus controller of the joint bus (minor frame `minor_frame_s`, default 50 ms = 20 Hz simulated;
major frame `major_frame_s`, default 1 s), remote terminal 10 of the ground bus, publisher of
/joint_states (one message per completed minor frame, from the polled telemetry) and of
/diagnostics (rig state, joint-bus and ground-bus health and utilization, per-joint status).

No-response deadline: in lockstep (use_sim_time) it is the 1553B timing model's (a transfer
whose RT has not answered by its start + command words + 14 us), since every answer sent is
delivered before simulated time moves on; on the wall clock a transfer not answered
`response_timeout_s` (default 20 ms) after its command is a no-response (a late answer is then
counted as one). Either way it is retried on the other bus (see hrm_msgs_py.mil1553's
bus_controller, whole-frame dispatch). The deadline is scheduled only while a transfer is open,
so the node does no work between frames.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt32MultiArray

from hrm_joint_sim.bus_schedule import ScheduleConfig, major_frame_utilization, schedule_load
from hrm_joint_sim.central_controller import CentralConfig, CentralController
from hrm_joint_sim.conversions import joint_state_msg
from hrm_joint_sim.parameters import CENTRAL_CONTROLLER
from hrm_msgs_py.conversions import segments_from_msg, segments_to_msg, topic_qos
from hrm_msgs_py.diagnostics import (
    ERROR,
    GROUND_BUS_RT_STATUS,
    JOINT_BUS_STATUS,
    OK,
    RIG_STATUS,
    WARN,
    compact_values,
    diagnostic_array,
    diagnostic_status,
    joint_subject,
    status_name,
)
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.mil1553 import Bus, BusSegment, Send
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_time import NodeTime, SingleDeadline
from hrm_msgs_py.protocol.states import RigState
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    GROUND_BUS_TOPIC,
    JOINT_BUS_TOPIC,
    JOINT_RT_ADDRESS,
    JOINT_STATES_TOPIC,
)


@dataclass(frozen=True)
class CentralNodeConfig:
    """Validated parameters of the central controller node."""

    core: CentralConfig
    diagnostics_period_s: float


class CentralControllerNode(RigNode):
    """BC of the joint bus, RT 10 of the ground bus, /joint_states publisher."""

    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('central_controller', **node_kwargs)
        self.node_time = NodeTime(self)
        self.config = self._read_config()
        self.core = CentralController(self.config.core)
        schedule = self.config.core.schedule
        self.load = schedule_load(schedule)
        self.major_utilization = major_frame_utilization(schedule)
        self.bad_segments = 0
        clock = self.node_time
        self._joint_pubs = {
            bus: clock.publisher(UInt32MultiArray, JOINT_BUS_TOPIC[bus]) for bus in Bus
        }
        self._ground_pubs = {
            bus: clock.publisher(UInt32MultiArray, GROUND_BUS_TOPIC[bus]) for bus in Bus
        }
        for bus in Bus:
            clock.subscription(
                UInt32MultiArray,
                JOINT_BUS_TOPIC[bus],
                lambda msg, bus=bus: self._on_joint_segment(bus, msg),
                sources=('rt',),
            )
            clock.subscription(
                UInt32MultiArray,
                GROUND_BUS_TOPIC[bus],
                lambda msg, bus=bus: self._on_ground_segment(bus, msg),
                sources=('bc',),
            )
        self._joint_states_pub = clock.publisher(JointState, JOINT_STATES_TOPIC)
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self._deadline = SingleDeadline(clock, self._on_deadline)
        clock.on_instant(self.core.swap_ground_buffers)
        clock.every(schedule.minor_frame_s, self._on_frame)
        clock.every(self.config.diagnostics_period_s, self._on_diagnostics)
        self._last_diag: tuple[float, dict[Bus, float], dict[Bus, float]] | None = None
        self._last_rig_state = self.core.rig_state
        self.get_logger().info(
            f'joint bus frame {schedule.minor_frame_s * 1e3:.1f} ms / major '
            f'{schedule.major_frame_s:.3f} s: busiest minor frame '
            f'{self.load.nominal.busy_us:.0f} us ({self.load.nominal.utilization:.2%}), with '
            f'every transfer retried {self.load.worst_case_retries.busy_us:.0f} us '
            f'({self.load.worst_case_retries.utilization:.2%}); fits: '
            f'{self.load.worst_case_retries.fits}'
        )

    def _read_config(self) -> CentralNodeConfig:
        values = declare(self, CENTRAL_CONTROLLER)
        core = CentralConfig(
            ScheduleConfig(values['minor_frame_s'], values['major_frame_s']),
            None if self.node_time.lockstep else values['response_timeout_s'],
            values['watchdog_s'],
            values['command_extrapolation_s'],
            values['offline_after_frames'],
            values['initial_positions_rad'],
        )
        return CentralNodeConfig(core, values['diagnostics_period_s'])

    def _now_s(self) -> float:
        return self.node_time.now_s()

    def _publish(self, sends: list[Send]) -> None:
        stamp_ns = self.node_time.now_ns()
        for bus in Bus:  # one message per bus: the BC's segments in bus order
            segments = [send.segment for send in sends if send.bus is bus]
            if segments:
                self._joint_pubs[bus].publish(segments_to_msg(segments, stamp_ns))
        self._deadline.follow(self.core.bc.deadline_s())
        sample = self.core.take_joint_state()
        if sample is not None:
            if self.node_time.lockstep:
                # A retried answer completes the frame after its first samples: the message
                # carries the instant it is published at (lockstep places it by its stamp).
                sample = replace(sample, time_s=max(sample.time_s, self._now_s()))
            self._joint_states_pub.publish(joint_state_msg(sample))
        if self.core.rig_state is not self._last_rig_state:
            message = f'rig state {self._last_rig_state.name} -> {self.core.rig_state.name}'
            if self.core.rig_state is RigState.FAULT:
                self.get_logger().error(f'{message}: {self.core.last_fault_reason}')
            else:
                self.get_logger().info(message)
            self._last_rig_state = self.core.rig_state

    def _segments(self, topic: str, msg: UInt32MultiArray) -> list[BusSegment]:
        try:
            return segments_from_msg(msg)
        except LinkError as error:
            self.bad_segments += 1
            self.get_logger().warn(f'bad carrier message on {topic}: {error}')
            return []

    def _on_frame(self) -> None:
        self._publish(self.core.start_frame(self._now_s()))

    def _on_deadline(self) -> None:
        self._publish(self.core.poll(self._now_s()))

    def _on_joint_segment(self, bus: Bus, msg: UInt32MultiArray) -> None:
        segments = [s for s in self._segments(JOINT_BUS_TOPIC[bus], msg) if s.source == 'rt']
        if segments:
            sends: list[Send] = []
            for segment in segments:
                sends += self.core.on_joint_segment(bus, segment, self._now_s())
            self._publish(sends)

    def _on_ground_segment(self, bus: Bus, msg: UInt32MultiArray) -> None:
        segments = [s for s in self._segments(GROUND_BUS_TOPIC[bus], msg) if s.source == 'bc']
        bad_before = self.core.counts['bad_ground_messages']
        answers = [
            a
            for a in (self.core.on_ground_segment(bus, s, self._now_s()) for s in segments)
            if a is not None
        ]
        if answers:
            self._ground_pubs[bus].publish(segments_to_msg(answers, self.node_time.now_ns()))
        self._publish(self.core.send_on_new_command(self._now_s()))
        if self.core.counts['bad_ground_messages'] > bad_before:
            self.get_logger().warn(f'refused ground message: {self.core.last_bad_ground_message}')

    def _on_diagnostics(self) -> None:
        now = self.node_time.now()
        now_s = now.nanoseconds * 1e-9
        core = self.core
        joint_busy = dict(core.bc.busy_us)
        ground_busy = dict(core.ground_busy_us)
        previous = self._last_diag
        self._last_diag = (now_s, joint_busy, ground_busy)
        elapsed_s = now_s - previous[0] if previous is not None else 0.0
        statuses: list[DiagnosticStatus] = []
        state = core.rig_state
        level = {
            RigState.RUN: OK,
            RigState.HOLD: OK,
            RigState.WATCHDOG_HOLD: WARN,
            RigState.ESTOP: ERROR,
            RigState.FAULT: ERROR,
        }[state]
        message = state.name + (f': {core.last_fault_reason}' if core.last_fault_reason else '')
        isolated = [j for j in sorted(core.joints) if core.is_isolated(j)]
        if isolated:
            message += (
                ' (isolated by the notebook, held: '
                + ', '.join(f'joint{j}' for j in isolated)
                + ')'
            )
        rig_values: dict[str, object] = dict(core.counts)
        rig_values.update(
            {
                'rig_state': state.name,
                'joints_online_mask': f'0x{core.joints_online_mask():02X}',
                'isolated_mask': f'0x{core.isolated_mask():02X}',
                'frame_overruns': core.bc.overruns,
                'fault_latched_s': (
                    'never' if core.fault_latched_s is None else f'{core.fault_latched_s:.6f}'
                ),
                'bad_carrier_messages': self.bad_segments,
                'last_bad_ground_message': core.last_bad_ground_message,
            }
        )
        statuses.append(
            diagnostic_status(
                status_name(self.get_name(), RIG_STATUS),
                'central_controller',
                level,
                message,
                compact_values(rig_values),
            )
        )
        for bus in Bus:
            counts = core.bc.counts[bus]
            used = (joint_busy[bus] - previous[1][bus]) if previous is not None else 0.0
            utilization = used / (elapsed_s * 1e6) if elapsed_s > 0 else 0.0
            trouble = counts['no_responses'] + counts['message_errors'] + counts['bad_responses']
            values: dict[str, object] = dict(counts)
            values.update(
                {
                    'utilization': utilization,
                    'schedule_busiest_minor_frame_us': self.load.nominal.busy_us,
                    'schedule_busiest_minor_frame_utilization': self.load.nominal.utilization,
                    'schedule_worst_case_with_retries_us': self.load.worst_case_retries.busy_us,
                    'schedule_major_frame_utilization': self.major_utilization,
                    'rts_preferring_this_bus': sum(
                        1 for b in core.bc.preferred.values() if b is bus
                    ),
                }
            )
            statuses.append(
                diagnostic_status(
                    status_name(self.get_name(), JOINT_BUS_STATUS[bus]),
                    JOINT_BUS_TOPIC[bus],
                    WARN if trouble else OK,
                    f'utilization {utilization:.2%}, {trouble} failed transfers',
                    compact_values(values),
                )
            )
        for bus in Bus:
            used = (ground_busy[bus] - previous[2][bus]) if previous is not None else 0.0
            utilization = used / (elapsed_s * 1e6) if elapsed_s > 0 else 0.0
            values = {
                key.split(':', 1)[1]: count
                for key, count in core.ground_rt.counts.items()
                if key.startswith(bus.value + ':')
            }
            values['utilization'] = utilization
            statuses.append(
                diagnostic_status(
                    status_name(self.get_name(), GROUND_BUS_RT_STATUS[bus]),
                    GROUND_BUS_TOPIC[bus],
                    OK,
                    f'utilization {utilization:.2%}',
                    compact_values(values),
                )
            )
        mask = core.joints_online_mask()
        for joint, record in sorted(core.joints.items()):
            online = bool(mask & (1 << (joint - 1)))
            flagged = record.terminal_flag_since_s is not None
            isolated = core.is_isolated(joint)
            statuses.append(
                diagnostic_status(
                    status_name(self.get_name(), joint_subject(joint)),
                    joint_subject(joint),
                    OK
                    if online and not record.faults and not flagged and not isolated
                    else (WARN if online or isolated else ERROR),
                    ('online' if online else 'offline')
                    + f' {record.faults!r}'
                    + (
                        ' isolated (given up by the notebook: held, faults ignored)'
                        if isolated
                        else ''
                    )
                    + (
                        ' terminal flag (a transceiver failed its built-in test)'
                        if flagged
                        else ''
                    ),
                    compact_values(
                        {
                            'position_rad': record.position_rad,
                            'velocity_rad_s': record.velocity_rad_s,
                            'isolated': str(isolated).lower(),
                            'faults': repr(record.faults),
                            'bit_word': f'0x{record.bit_word:04X}',
                            'silent_frames': record.silent_frames,
                            'offline_since_s': (
                                'online'
                                if record.offline_since_s is None
                                else f'{record.offline_since_s:.6f}'
                            ),
                            'servo_fault_since_s': (
                                'none'
                                if record.servo_fault_since_s is None
                                else f'{record.servo_fault_since_s:.6f}'
                            ),
                            'terminal_flag_since_s': (
                                'none'
                                if record.terminal_flag_since_s is None
                                else f'{record.terminal_flag_since_s:.6f}'
                            ),
                            'telemetry_sample_time_s': record.sample_time_s,
                            'preferred_bus': core.bc.preferred[JOINT_RT_ADDRESS[joint]].name,
                        }
                    ),
                )
            )
        self._diagnostics_pub.publish(diagnostic_array(now.to_msg(), statuses))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_joint_sim central_controller`."""
    return run_node('central_controller', CentralControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
