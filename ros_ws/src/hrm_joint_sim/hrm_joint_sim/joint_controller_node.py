"""Joint controller node (`ros2 run hrm_joint_sim joint_controller --ros-args -p joint_index:=3`).

One process per joint, node name joint_controller_<i> (`joint_index`, from `-p` or a params file,
read from the arguments before the node is created: joint_index_at_start): a 1553B remote terminal
(RT address `topics.JOINT_RT_ADDRESS[i]`) on joint bus A and B in front of the servo model. Every
BC segment on either bus is handed to the terminal, which answers on the same bus; the servo is
advanced to the current time on every transfer. In lockstep (use_sim_time) that is all: the servo
state at any instant follows from its model, so the node works only when the bus speaks. On the
wall clock a slow timer (`update_period_s`) also advances it, so its own command watchdog holds the
joint when the bus falls silent.

Fault injection parameters, settable at run time with `ros2 param set`: fault_no_response,
fault_stuck, fault_drift_rad_s, fault_dead_bus ('' | 'a' | 'b' | 'ab'), and word errors in the
answers on one bus: fault_word_error_bus ('' | 'a' | 'b'), fault_word_error_kind ('parity' |
'sync'), fault_word_error_every (every n-th answer there).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import UInt32MultiArray

from hrm_joint_sim.joint_rt_application import JointRtApplication
from hrm_joint_sim.parameters import FAULT_PARAMETERS, JOINT_CONTROLLER, SERVO_FIELDS
from hrm_joint_sim.servo import Servo, ServoConfig, ServoFaultInjection
from hrm_msgs_py.conversions import (
    segment_source_of_cdr,
    segments_from_msg,
    segments_to_msg,
    topic_qos,
)
from hrm_msgs_py.diagnostics import (
    ERROR,
    OK,
    SERVO_AND_TERMINAL_STATUS,
    WARN,
    compact_values,
    diagnostic_array,
    diagnostic_status,
    joint_subject,
    status_name,
)
from hrm_msgs_py.errors import ConfigError, LinkError
from hrm_msgs_py.mil1553 import Bus, LinkFaults, RemoteTerminal
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.ros_parameters import check_changes, current_values, declare
from hrm_msgs_py.start_arguments import start_parameter
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC, JOINT_BUS_TOPIC, JOINT_RT_ADDRESS


@dataclass(frozen=True)
class JointControllerConfig:
    """Validated structural parameters of one joint controller."""

    joint_index: int
    initial_position_rad: float
    servo: ServoConfig
    update_period_s: float
    diagnostics_period_s: float

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> JointControllerConfig:
        """The config from the checked values of the JOINT_CONTROLLER table."""
        servo = ServoConfig(**{field: values[name] for name, field in SERVO_FIELDS.items()})
        return cls(
            values['joint_index'],
            values['initial_position_rad'],
            servo,
            values['update_period_s'],
            values['diagnostics_period_s'],
        )

    def __post_init__(self) -> None:
        if not (
            self.servo.position_min_rad <= self.initial_position_rad <= self.servo.position_max_rad
        ):
            raise ConfigError(
                'initial_position_rad',
                self.initial_position_rad,
                f'within [{self.servo.position_min_rad}, {self.servo.position_max_rad}] rad',
            )


def joint_index_at_start(argv: Sequence[str]) -> int:
    """joint_index as the start-up arguments give it (`-p`, a params file), 1 when unset.

    The node is named after its joint, so the index is needed before the node exists; it is
    read from the arguments (hrm_msgs_py.start_arguments: a probe node's destruction could hang)
    and checked against what the node itself reads.
    """
    override = start_parameter(argv, 'joint_index', 'joint_controller')
    row = JOINT_CONTROLLER['joint_index']
    return row.default if override is None else row.check(override)


class JointControllerNode(RigNode):
    """Remote terminal + servo of one joint."""

    def __init__(self, joint_index: int = 1, **node_kwargs: object) -> None:
        overrides = list(node_kwargs.pop('parameter_overrides', []) or [])
        if not any(p.name == 'joint_index' for p in overrides):
            overrides.append(Parameter('joint_index', value=joint_index))
        super().__init__(
            f'joint_controller_{joint_index}', parameter_overrides=overrides, **node_kwargs
        )
        self.node_time = NodeTime(self)
        self.config = self._read_config()
        if self.config.joint_index != joint_index:
            raise ConfigError(
                'joint_index',
                self.config.joint_index,
                f'the index the node was named for ({joint_index})',
            )
        now_s = self._now_s()
        self.servo = Servo(self.config.servo, self.config.initial_position_rad, now_s)
        self.application = JointRtApplication(self.servo)
        self.terminal = RemoteTerminal(JOINT_RT_ADDRESS[joint_index], self.application)
        self._apply_faults(JOINT_CONTROLLER.check(current_values(self, FAULT_PARAMETERS)))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.bad_segments = 0
        clock = self.node_time
        self._bus_pubs = {
            bus: clock.publisher(UInt32MultiArray, JOINT_BUS_TOPIC[bus]) for bus in Bus
        }
        for bus in Bus:
            clock.subscription(
                UInt32MultiArray,
                JOINT_BUS_TOPIC[bus],
                lambda raw, bus=bus: self._on_raw_segment(bus, raw),
                raw=True,
                sources=('bc',),
            )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        if not clock.lockstep:
            clock.every(self.config.update_period_s, self._on_update)
        clock.every(self.config.diagnostics_period_s, self._on_diagnostics)
        self.get_logger().info(
            f'joint {joint_index} as RT {self.terminal.rt_address} on '
            f'{JOINT_BUS_TOPIC[Bus.A]} and {JOINT_BUS_TOPIC[Bus.B]}, '
            f'q0={self.config.initial_position_rad:.6f} rad'
        )

    def _read_config(self) -> JointControllerConfig:
        return JointControllerConfig.from_values(declare(self, JOINT_CONTROLLER))

    def _apply_faults(self, values: Mapping[str, object]) -> None:
        """Apply the checked fault parameters."""
        link = LinkFaults(
            values['fault_no_response'],
            values['fault_dead_bus'],
            values['fault_word_error_bus'],
            values['fault_word_error_kind'],
            values['fault_word_error_every'],
        )
        servo = ServoFaultInjection(values['fault_stuck'], values['fault_drift_rad_s'])
        self.servo.advance_to(self._now_s())
        self.terminal.set_faults(link)
        self.servo.set_injection(servo)

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            values = check_changes(
                JOINT_CONTROLLER, current_values(self, FAULT_PARAMETERS), parameters
            )
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if values is None:
            return SetParametersResult(successful=True)
        self._apply_faults(values)
        self.get_logger().warn(f'fault injection now {values}')
        return SetParametersResult(successful=True)

    def _now_s(self) -> float:
        return self.node_time.now_s()

    def _on_raw_segment(self, bus: Bus, raw: bytes) -> None:
        """The other terminals' answers are skipped undecoded: a remote terminal only acts on
        what the bus controller sends."""
        if segment_source_of_cdr(raw) == 'rt':
            return
        self._on_segment(bus, deserialize_message(raw, UInt32MultiArray))

    def _on_segment(self, bus: Bus, msg: UInt32MultiArray) -> None:
        try:
            segments = segments_from_msg(msg)
        except LinkError as error:
            self.bad_segments += 1
            self.get_logger().warn(f'bad carrier message on bus {bus.name}: {error}')
            return
        now_s = self._now_s()
        answers = [
            a
            for a in (self.terminal.on_bc_segment(bus, s, now_s) for s in segments)
            if a is not None
        ]
        if answers:  # this terminal's answers to the message, in bus order
            self._bus_pubs[bus].publish(segments_to_msg(answers, self.node_time.now_ns()))

    def _on_update(self) -> None:
        self.servo.advance_to(self._now_s())

    def _on_diagnostics(self) -> None:
        now = self.node_time.now()
        self.servo.advance_to(now.nanoseconds * 1e-9)
        state = self.servo.state()
        faults = state.faults
        link = self.terminal.faults
        injected = (
            link.injected
            or self.servo.injection.stuck
            or (self.servo.injection.drift_rad_s != 0.0)
        )
        level = ERROR if self.servo.subsystem_fault() else (WARN if faults or injected else OK)
        values: dict[str, object] = {
            'rt_address': self.terminal.rt_address,
            'position_rad': state.position_rad,
            'measured_rad': state.measured_rad,
            'velocity_rad_s': state.velocity_rad_s,
            'mode': state.mode.name,
            'faults': repr(faults),
            'commands_accepted': self.servo.commands_accepted,
            'commands_rejected': self.servo.commands_rejected,
            'watchdog_expiries': self.servo.watchdog_expiries,
            'telemetry_frame_counter': self.application.frame_counter,
            'bad_carrier_messages': self.bad_segments,
            'fault_no_response': link.no_response,
            'fault_dead_bus': link.dead_bus,
            'fault_word_error_bus': link.word_error_bus,
            'fault_word_error_kind': link.word_error_kind,
            'fault_word_error_every': link.word_error_every,
            'fault_stuck': self.servo.injection.stuck,
            'fault_drift_rad_s': self.servo.injection.drift_rad_s,
        }
        values.update(
            {
                f'bus_{key.replace(":", "_")}': count
                for key, count in sorted(self.terminal.counts.items())
            }
        )
        message = f'{state.mode.name} {faults!r}' + (' (faults injected)' if injected else '')
        status = diagnostic_status(
            status_name(self.get_name(), SERVO_AND_TERMINAL_STATUS),
            joint_subject(self.config.joint_index),
            level,
            message,
            compact_values(values),
        )
        self._diagnostics_pub.publish(diagnostic_array(now.to_msg(), [status]))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_joint_sim joint_controller`."""
    argv = sys.argv if args is None else args
    return run_node(
        'joint_controller', lambda: JointControllerNode(joint_index_at_start(argv)), args
    )


if __name__ == '__main__':
    sys.exit(main())
