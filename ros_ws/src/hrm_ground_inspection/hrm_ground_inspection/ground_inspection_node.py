"""Ground inspection node (`ros2 run hrm_ground_inspection ground_inspection`, /ground_inspection).

Bus controller of the ground bus A/B toward the central controller (RT 10), UDP peer of the
simulation notebook, and recorder of every link transfer into an MCAP rosbag2 bag. The logic is
in relay.GroundInspectionRelay and recorder.BagRecorder; this node wires topics and timers:

- frames start every `frame_period_s` (in lockstep at `frame_phase_s` into each period, so a
  ground frame never shares an instant with a joint-bus frame) and the BC's no-response
  deadline is scheduled while a transfer is in flight: the 1553B timing model's in lockstep,
  `response_timeout_s` on the wall clock (see relay.py);
- ground bus topics in (RT answers) and out (BC segments), UDP datagrams in and out;
- topics.GROUND_TELEMETRY_TOPIC (sensor_msgs/JointState) with each frame's decoded telemetry;
- raw (serialized) subscriptions of `record_topics` into the bag. In lockstep each message is
  stamped with its own simulated instant and an instant's messages are written once it is over,
  ordered by (stamp, topic, bytes), so two runs of a scenario give the same bag; on the wall
  clock, with the receipt time. Every message is stored with its CDR padding zeroed
  (cdr_canonical). The telemetry this node publishes goes into the bag directly;
  the open chunk and metadata.yaml are written out every `bag_flush_period_s`;
- link fault injection on the incoming UDP link (hrm_msgs_py.link_faults_node: the
  `link_fault_*` parameters, settable at run time); the recorder stores the link as it was sent;
- /diagnostics every `diagnostics_period_s`: ground bus health and utilization, UDP link
  counters (with the injected faults), relay state, recorder totals.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_ground_inspection.cdr_canonical import canonical_cdr
from hrm_ground_inspection.conversions import (
    message_class,
    recorded_topic,
    telemetry_to_joint_state,
)
from hrm_ground_inspection.errors import GroundInspectionError
from hrm_ground_inspection.parameters import GROUND_INSPECTION, INCOMING_LINKS
from hrm_ground_inspection.recorder import BagRecorder
from hrm_ground_inspection.relay import (
    GroundInspectionRelay,
    RelayConfig,
    RelayStep,
    worst_case_frame_load,
)
from hrm_msgs_py.conversions import (
    datagram_from_msg,
    datagram_stamp_of_cdr,
    datagram_to_msg,
    header_stamp_of_cdr,
    segment_stamp_of_cdr,
    segments_from_msg,
    segments_to_msg,
    topic_qos,
)
from hrm_msgs_py.diagnostics import (
    ERROR,
    GROUND_BUS_STATUS,
    OK,
    RECORDER_STATUS,
    RELAY_STATUS,
    UDP_LINK_TO_NOTEBOOK_STATUS,
    WARN,
    diagnostic_array,
    diagnostic_status,
    sorted_values,
    status_name,
)
from hrm_msgs_py.errors import ConfigError, KeyFileError, LinkError
from hrm_msgs_py.link_faults_node import LinkFaultParameters
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_parameters import LINK_FAULT_PARAMETERS
from hrm_msgs_py.node_time import NodeTime, SingleDeadline
from hrm_msgs_py.protocol.states import RigState
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    CENTRAL_CONTROLLER_GROUND_RT_ADDRESS,
    DIAGNOSTICS_TOPIC,
    GROUND_BUS_TOPIC,
    GROUND_TELEMETRY_TOPIC,
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import DEFAULT_KEY_FILE, load_key, session_sender_id

_RECORD_STAMPS = {
    'std_msgs/msg/UInt32MultiArray': segment_stamp_of_cdr,
    'std_msgs/msg/UInt8MultiArray': datagram_stamp_of_cdr,
    'sensor_msgs/msg/JointState': header_stamp_of_cdr,
}
"""Type -> the simulated instant a serialized message of that type carries."""


def default_bag_path() -> str:
    """outputs/bag_<local wall time>, as rosbag2 names its default folders."""
    return 'outputs/bag_' + time.strftime('%Y_%m_%d-%H_%M_%S')


@dataclass(frozen=True)
class GroundInspectionConfig:
    """Validated parameters of the node (the relay's plus key, bag and diagnostics settings)."""

    relay: RelayConfig
    key_file: str
    bag_path: str
    bag_chunk_bytes: int
    bag_flush_period_s: float
    record_topics: tuple[str, ...]
    diagnostics_period_s: float
    frame_phase_s: float = 0.025

    def __post_init__(self) -> None:
        if not 0.0 <= self.frame_phase_s < self.relay.frame_period_s:
            raise ConfigError(
                'frame_phase_s',
                self.frame_phase_s,
                f'0 .. below frame_period_s ({self.relay.frame_period_s} s)',
            )


class GroundInspectionNode(RigNode):
    """The ground inspection equipment: ground-bus BC, notebook UDP peer, link recorder."""

    def __init__(self, node_name: str = 'ground_inspection', **kwargs: object) -> None:
        super().__init__(node_name, **kwargs)
        self.node_time = NodeTime(self)
        self.config = self._read_config()
        self.link_faults = LinkFaultParameters(self, INCOMING_LINKS)
        key = self._load_key(self.config.key_file)
        self.relay = GroundInspectionRelay(self.config.relay, key)
        self.recorder: BagRecorder | None = None
        if self.config.bag_path:
            try:
                self.recorder = BagRecorder(
                    self.config.bag_path,
                    [recorded_topic(t) for t in self.config.record_topics],
                    self.config.bag_chunk_bytes,
                    {
                        'recorder_node': self.get_fully_qualified_name(),
                        'timestamps': 'node clock at receipt',
                    },
                )
            except GroundInspectionError as error:
                raise ConfigError('bag_path', self.config.bag_path, str(error)) from None
        try:
            self._wire(key_loaded=key is not None)
        except BaseException:
            # Refused or interrupted (Ctrl-C while starting): run_node gets no node to destroy,
            # so the bag already open is closed here and stays readable.
            if self.recorder is not None:
                self.recorder.close()
            raise

    def _wire(self, key_loaded: bool) -> None:
        """Publishers, subscriptions, timers and the recorder's feeds."""
        clock = self.node_time
        clock.on_admitted(
            lambda after_ns: self.relay.set_sender_id(session_sender_id(self.get_name(), after_ns))
        )
        self._bus_pubs = {
            bus: clock.publisher(UInt32MultiArray, GROUND_BUS_TOPIC[bus]) for bus in Bus
        }
        self._udp_pub = clock.publisher(UInt8MultiArray, UDP_INSPECTION_TO_NOTEBOOK)
        self._telemetry_pub = self.create_publisher(
            JointState, GROUND_TELEMETRY_TOPIC, topic_qos(GROUND_TELEMETRY_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        for bus in Bus:
            clock.subscription(
                UInt32MultiArray,
                GROUND_BUS_TOPIC[bus],
                lambda msg, bus=bus: self._on_bus(bus, msg),
                sources=('rt',),
            )
        clock.subscription(
            UInt8MultiArray,
            UDP_NOTEBOOK_TO_INSPECTION,
            self.link_faults.wrap(UDP_NOTEBOOK_TO_INSPECTION, self._on_datagram),
        )
        self._record_queue: list[tuple[int, str, bytes]] = []
        if self.recorder is not None:
            for topic in self.config.record_topics:
                if topic == GROUND_TELEMETRY_TOPIC:
                    continue  # published here: written as it is published
                spec = recorded_topic(topic)
                clock.subscription(
                    message_class(spec.type_name),
                    topic,
                    lambda data, topic=topic: self._on_record(topic, data),
                    raw=True,
                )
            self.create_timer(
                self.config.bag_flush_period_s,
                self.recorder.flush,
                clock=Clock(clock_type=ClockType.STEADY_TIME),
            )
            clock.on_instant(self._write_finished_instants)
        self._deadline = SingleDeadline(clock, self._on_tick)
        clock.every(
            self.config.relay.frame_period_s, self._on_tick, phase_s=self.config.frame_phase_s
        )
        clock.every(self.config.diagnostics_period_s, self._on_diagnostics)
        self._last_counts: dict[str, float] = {}
        self._last_diag_s: float | None = None
        load = worst_case_frame_load(self.config.relay)
        self.get_logger().info(
            f'ground bus BC: frame {self.config.relay.frame_period_s * 1e3:.0f} ms, worst-case '
            f'frame load {load.busy_us:.0f} us ({load.utilization:.1%}); operator key '
            f'{"loaded" if key_loaded else "NOT loaded: ESTOP/START datagrams will be refused"}; '
            f'bag {self.recorder.bag_dir if self.recorder else "disabled"}'
        )

    def _read_config(self) -> GroundInspectionConfig:
        values = declare(
            self,
            GROUND_INSPECTION.without(LINK_FAULT_PARAMETERS),
            {
                'key_file': os.environ.get('HRM_KEY_FILE', DEFAULT_KEY_FILE),
                'bag_path': default_bag_path(),
            },
        )
        lockstep = self.node_time.lockstep
        relay = RelayConfig(
            frame_period_s=values['frame_period_s'],
            health_every_frames=values['health_every_frames'],
            response_timeout_s=None if lockstep else values['response_timeout_s'],
            command_max_age_s=values['command_max_age_s'],
            max_commands_per_frame=values['max_commands_per_frame'],
            response_timeout_wall_s=0.0 if lockstep else values['response_timeout_wall_s'],
            switch_after_failures=values['switch_after_failures'],
        )
        return GroundInspectionConfig(
            relay,
            values['key_file'],
            values['bag_path'],
            values['bag_chunk_bytes'],
            values['bag_flush_period_s'],
            values['record_topics'],
            values['diagnostics_period_s'],
            values['frame_phase_s'],
        )

    @staticmethod
    def _load_key(key_file: str) -> bytes | None:
        if not key_file:
            return None
        try:
            return load_key(Path(key_file).expanduser())
        except KeyFileError as error:
            raise ConfigError('key_file', key_file, str(error)) from None

    def _now_s(self) -> float:
        return self.node_time.now_s()

    def _emit(self, step: RelayStep) -> None:
        stamp_ns = self.node_time.now_ns()
        for send in step.bus_sends:
            self._bus_pubs[send.bus].publish(segments_to_msg((send.segment,), stamp_ns))
        for datagram in step.datagrams:
            self._udp_pub.publish(datagram_to_msg(datagram))
        if step.telemetry is not None:
            msg = telemetry_to_joint_state(step.telemetry)
            self._telemetry_pub.publish(msg)
            if self.recorder is not None and GROUND_TELEMETRY_TOPIC in self.config.record_topics:
                self._record(
                    GROUND_TELEMETRY_TOPIC,
                    canonical_cdr('sensor_msgs/msg/JointState', serialize_message(msg)),
                    stamp_ns,
                )
        for warning in step.warnings:
            self.get_logger().warning(warning, throttle_duration_sec=1.0)
        self._deadline.follow(self.relay.bc.deadline_s())

    def _on_tick(self) -> None:
        self._emit(self.relay.on_tick(self._now_s(), time.monotonic()))

    def _on_bus(self, bus: Bus, msg: UInt32MultiArray) -> None:
        try:
            segments = segments_from_msg(msg)
        except LinkError as error:
            self.relay.counters['bad_carrier'] += 1
            self.get_logger().warning(
                f'bad carrier message on ground bus {bus.name}: {error}', throttle_duration_sec=1.0
            )
            return
        for segment in segments:
            self._emit(self.relay.on_bus_segment(bus, segment, self._now_s(), time.monotonic()))

    def _on_datagram(self, msg: UInt8MultiArray) -> None:
        outcome = self.relay.on_datagram(datagram_from_msg(msg), self._now_s())
        if not outcome.accepted and outcome.kind != 'JOINT_COMMAND':
            self.get_logger().warning(
                f'datagram {outcome.kind} dropped: {outcome.reason}', throttle_duration_sec=1.0
            )
        elif outcome.reason:
            self.get_logger().info(f'{outcome.kind}: {outcome.reason}')
        for reply in outcome.replies:
            self._udp_pub.publish(datagram_to_msg(reply))
        self._emit(self.relay.forward_now(self._now_s(), time.monotonic()))

    def _on_record(self, topic: str, data: bytes) -> None:
        data = canonical_cdr(recorded_topic(topic).type_name, data)
        if not self.node_time.lockstep:
            self.recorder.write(topic, data, self.get_clock().now().nanoseconds)
            return
        stamp = _RECORD_STAMPS[recorded_topic(topic).type_name](data)
        self._record(topic, data, self.node_time.now_ns() if stamp is None else stamp)

    def _record(self, topic: str, data: bytes, stamp_ns: int) -> None:
        if self.node_time.lockstep:
            self._record_queue.append((stamp_ns, topic, data))
        else:
            self.recorder.write(topic, data, stamp_ns)

    def _write_finished_instants(self, final: bool = False) -> None:
        """Write the messages of the instants before the current one, in canonical order."""
        now_ns = self.node_time.now_ns()
        done = sorted(e for e in self._record_queue if final or e[0] < now_ns)
        if not done:
            return
        self._record_queue = [e for e in self._record_queue if not final and e[0] >= now_ns]
        for stamp_ns, topic, data in done:
            self.recorder.write(topic, data, stamp_ns)

    def _on_diagnostics(self) -> None:
        now_s = self._now_s()
        now = self.node_time.now()
        period_s = (
            (now_s - self._last_diag_s)
            if self._last_diag_s is not None
            else (self.config.diagnostics_period_s)
        )
        self._last_diag_s = now_s
        counts = self._snapshot()
        delta = {key: value - self._last_counts.get(key, 0) for key, value in counts.items()}
        self._last_counts = counts
        name = self.get_name()
        bc = self.relay.bc
        bus_values: dict[str, object] = {
            'primary_bus': bc.preferred[CENTRAL_CONTROLLER_GROUND_RT_ADDRESS].name,
            'frames': bc.frames,
            'frame_overruns': bc.overruns,
            'bus_switches': bc.bus_switches,
            'frames_skipped': self.relay.counters['frames_skipped'],
            'last_error': bc.last_error or 'none',
            'frame_period_s': self.config.relay.frame_period_s,
            'worst_case_frame_utilization': (
                f'{worst_case_frame_load(self.config.relay).utilization:.4f}'
            ),
        }
        for bus, counts in bc.counts.items():
            for field, count in (
                ('transfers', counts['transfers']),
                ('no_responses', counts['no_responses']),
                ('message_errors', bc.failed_answers(bus)),
                ('retries', counts['retries']),
                ('unexpected_responses', counts['unexpected_answers']),
                ('late_responses', counts['late_answers']),
            ):
                bus_values[f'bus_{bus.value}_{field}'] = count
            busy_delta = delta.get(f'busy_us_{bus.value}', 0.0)
            bus_values[f'bus_{bus.value}_utilization'] = (
                f'{busy_delta / (period_s * 1e6):.4f}' if period_s > 0 else 'n/a'
            )
        trouble = sum(
            delta.get(f'{k}_{b.value}', 0) for k in ('no_responses', 'message_errors') for b in Bus
        )
        polled = delta.get('telemetry_out', 0) > 0
        bus_level = ERROR if not polled else WARN if trouble else OK
        bus_message = (
            'no joint state polled in the last period'
            if not polled
            else f'{trouble} no-responses/message errors in the last period'
            if trouble
            else 'ok'
        )
        counters = self.relay.counters
        udp_values = {
            key: value for key, value in counters.items() if key.startswith(('datagrams_', 'bad:'))
        }
        udp_values['telemetry_rate_hz'] = (
            f'{delta.get("telemetry_out", 0) / period_s:.2f}' if period_s > 0 else 'n/a'
        )
        udp_values.update(self.link_faults.diagnostics())
        bad = delta.get('datagrams_bad', 0)
        injected = self.link_faults.active
        health = self.relay.health
        relay_values: dict[str, object] = {
            key: value
            for key, value in counters.items()
            if key.startswith(
                (
                    'commands_',
                    'rig_command:',
                    'failed:',
                    'estop',
                    'refused',
                    'unexpected_type',
                    'bad_rt_data',
                    'bad_carrier',
                )
            )
        }
        relay_values['estop_latched'] = self.relay.estop_latched
        relay_values['last_forwarded_sequence'] = self.relay.last_forwarded_sequence
        relay_values['rig_state'] = health.rig_state.name if health else 'unknown'
        if health is not None:
            relay_values['joints_online_mask'] = f'0x{health.joints_online_mask:02X}'
            relay_values['joint_faults'] = ' '.join(f'{int(f):#06x}' for f in health.joint_faults)
            for label, bus_health in (
                ('joint_bus_a', health.bus_a),
                ('joint_bus_b', health.bus_b),
            ):
                for field in ('transfers', 'no_responses', 'message_errors', 'retries'):
                    relay_values[f'{label}_{field}'] = getattr(bus_health, field)
        rig_state = health.rig_state if health else None
        relay_level = (
            ERROR
            if rig_state is RigState.FAULT
            else WARN
            if self.relay.estop_latched or rig_state in (RigState.ESTOP, RigState.WATCHDOG_HOLD)
            else OK
        )
        statuses = [
            diagnostic_status(
                status_name(name, GROUND_BUS_STATUS),
                'ground_bus',
                bus_level,
                bus_message,
                sorted_values(bus_values),
            ),
            diagnostic_status(
                status_name(name, UDP_LINK_TO_NOTEBOOK_STATUS),
                'udp_notebook',
                WARN if bad or injected else OK,
                (f'{bad} bad datagrams in the last period' if bad else 'ok')
                + (' (link faults injected)' if injected else ''),
                sorted_values(udp_values),
            ),
            diagnostic_status(
                status_name(name, RELAY_STATUS),
                'ground_inspection',
                relay_level,
                f'rig {relay_values["rig_state"]}'
                + (', e-stop latched' if self.relay.estop_latched else ''),
                sorted_values(relay_values),
            ),
        ]
        if self.recorder is not None:
            stats = self.recorder.stats
            values = {
                'bag_path': str(self.recorder.bag_dir),
                'messages': stats.messages,
                'bytes': stats.bytes,
                'chunks': stats.chunks,
                **{f'count:{topic}': count for topic, count in stats.per_topic.items()},
            }
            statuses.append(
                diagnostic_status(
                    status_name(name, RECORDER_STATUS),
                    'recorder',
                    OK,
                    'recording',
                    sorted_values(values),
                )
            )
        self._diagnostics_pub.publish(diagnostic_array(now.to_msg(), statuses))

    def _snapshot(self) -> dict[str, float]:
        counts: dict[str, float] = dict(self.relay.counters)
        bc = self.relay.bc
        for bus in Bus:
            counts[f'busy_us_{bus.value}'] = bc.busy_us[bus]
            counts[f'no_responses_{bus.value}'] = bc.counts[bus]['no_responses']
            counts[f'message_errors_{bus.value}'] = bc.failed_answers(bus)
        return counts

    def destroy_node(self) -> None:
        """Close the bag (summary, footer, final metadata.yaml) before the node goes."""
        if self.recorder is not None:
            self._write_finished_instants(final=True)
            self.recorder.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_ground_inspection ground_inspection`."""
    return run_node(
        'ground_inspection',
        GroundInspectionNode,
        args,
    )


if __name__ == '__main__':
    sys.exit(main())
