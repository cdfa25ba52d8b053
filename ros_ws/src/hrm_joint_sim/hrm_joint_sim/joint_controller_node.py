"""Joint controller node (`ros2 run hrm_joint_sim joint_controller --ros-args -p joint_index:=3`).

One process per joint, node name joint_controller_<i>: a 1553B remote terminal (RT address
`topics.JOINT_RT_ADDRESS[i]`) on joint bus A and B in front of the servo model. Every BC segment
on either bus is handed to the terminal, which answers on the same bus; the servo is advanced to
the current time on every transfer. In lockstep (use_sim_time) that is all: the servo state at
any instant follows from its model, so the node works only when the bus speaks. On the wall
clock a slow timer (`update_period_s`) also advances it, so its own command watchdog holds the
joint when the bus falls silent.

Fault injection parameters, settable at run time with `ros2 param set`: fault_no_response,
fault_stuck, fault_drift_rad_s, fault_dead_bus ('' | 'a' | 'b' | 'ab'), and word errors in the
answers on one bus: fault_word_error_bus ('' | 'a' | 'b'), fault_word_error_kind ('parity' |
'sync'), fault_word_error_every (every n-th answer there).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import UInt32MultiArray

from hrm_joint_sim.conversions import diagnostic_array, diagnostic_status
from hrm_joint_sim.errors import START_ERRORS, ConfigError
from hrm_joint_sim.joint_rt_application import JointRtApplication
from hrm_joint_sim.parameters import declare_bool, declare_float, declare_int, declare_string
from hrm_joint_sim.servo import Servo, ServoConfig, ServoFaultInjection
from hrm_msgs_py.conversions import (
    segment_source_of_cdr,
    segments_from_msg,
    segments_to_msg,
    topic_qos,
)
from hrm_msgs_py.errors import ConfigError as LinkConfigError
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.mil1553 import Bus, LinkFaults, RemoteTerminal
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC, JOINT_BUS_TOPIC, JOINT_RT_ADDRESS

_FAULT_PARAMETERS = (
    'fault_no_response',
    'fault_stuck',
    'fault_drift_rad_s',
    'fault_dead_bus',
    'fault_word_error_bus',
    'fault_word_error_kind',
    'fault_word_error_every',
)


@dataclass(frozen=True)
class JointControllerConfig:
    """Validated structural parameters of one joint controller."""

    joint_index: int
    initial_position_rad: float
    servo: ServoConfig
    update_period_s: float
    diagnostics_period_s: float

    def __post_init__(self) -> None:
        if self.joint_index not in JOINT_RT_ADDRESS:
            raise ConfigError(
                'joint_index', self.joint_index, f'one of {sorted(JOINT_RT_ADDRESS)}'
            )
        if not (
            math.isfinite(self.initial_position_rad)
            and self.servo.position_min_rad
            <= self.initial_position_rad
            <= self.servo.position_max_rad
        ):
            raise ConfigError(
                'initial_position_rad',
                self.initial_position_rad,
                f'within [{self.servo.position_min_rad}, {self.servo.position_max_rad}] rad',
            )
        if not 0.001 <= self.update_period_s <= 1.0:
            raise ConfigError('update_period_s', self.update_period_s, 'in [0.001, 1] s')
        if not 0.05 <= self.diagnostics_period_s <= 60.0:
            raise ConfigError('diagnostics_period_s', self.diagnostics_period_s, 'in [0.05, 60] s')


def joint_index_from_args(args: Sequence[str]) -> int:
    """joint_index given as `-p joint_index:=N` / `--param joint_index:=N` (1 when absent)."""
    index = 1
    for flag, value in zip(args, [*args[1:], ''], strict=True):
        if flag in ('-p', '--param') and value.startswith('joint_index:='):
            try:
                index = int(value.split(':=', 1)[1])
            except ValueError:
                raise ConfigError('joint_index', value, 'an integer 1..7') from None
    return index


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
                f'the index the node was named for ({joint_index}); pass it on '
                'the command line as -p joint_index:=N',
            )
        now_s = self._now_s()
        self.servo = Servo(self.config.servo, self.config.initial_position_rad, now_s)
        self.application = JointRtApplication(self.servo)
        self.terminal = RemoteTerminal(JOINT_RT_ADDRESS[joint_index], self.application)
        self._apply_faults({name: self.get_parameter(name).value for name in _FAULT_PARAMETERS})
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
        defaults = ServoConfig()
        joint_index = declare_int(
            self, 'joint_index', 1, 'joint 1..7 (picks the RT address)', 1, 7
        )
        initial = declare_float(
            self, 'initial_position_rad', 0.0, 'joint angle [rad] at start-up', -7.9, 7.9
        )
        servo = ServoConfig(
            position_min_rad=declare_float(
                self,
                'position_min_rad',
                defaults.position_min_rad,
                'hard lower joint limit [rad]',
                -7.9,
                0.0,
            ),
            position_max_rad=declare_float(
                self,
                'position_max_rad',
                defaults.position_max_rad,
                'hard upper joint limit [rad]',
                0.0,
                7.9,
            ),
            speed_limit_rad_s=declare_float(
                self,
                'speed_limit_rad_s',
                defaults.speed_limit_rad_s,
                'joint speed limit [rad/s]',
                1e-6,
                10.0,
            ),
            accel_limit_rad_s2=declare_float(
                self,
                'accel_limit_rad_s2',
                defaults.accel_limit_rad_s2,
                'joint acceleration limit [rad/s^2]',
                1e-6,
                100.0,
            ),
            encoder_lsb_rad=declare_float(
                self,
                'encoder_lsb_rad',
                defaults.encoder_lsb_rad,
                'encoder quantization step [rad]',
                1e-12,
                0.01,
            ),
            position_gain_1_s=declare_float(
                self,
                'position_gain_1_s',
                defaults.position_gain_1_s,
                'position loop gain [1/s] (<= 0.5/servo_step_s)',
                0.0,
                5000.0,
            ),
            step_s=declare_float(
                self,
                'servo_step_s',
                defaults.step_s,
                'servo integration step [s, simulated]',
                1e-4,
                0.1,
            ),
            watchdog_s=declare_float(
                self,
                'watchdog_s',
                defaults.watchdog_s,
                'hold when no command arrived for this long [s]',
                0.01,
                60.0,
            ),
            tracking_error_limit_rad=declare_float(
                self,
                'tracking_error_limit_rad',
                defaults.tracking_error_limit_rad,
                'set-point error [rad] reported as TRACKING_ERROR',
                1e-6,
                1.0,
            ),
            stall_time_s=declare_float(
                self,
                'stall_time_s',
                defaults.stall_time_s,
                'demand without motor motion for this long [s] is a stall (TRACKING_ERROR)',
                1e-4,
                10.0,
            ),
            encoder_mismatch_limit_rad=declare_float(
                self,
                'encoder_mismatch_limit_rad',
                defaults.encoder_mismatch_limit_rad,
                'link- vs motor-side encoder disagreement [rad] reported as ENCODER',
                1e-9,
                1.0,
            ),
        )
        update = declare_float(
            self,
            'update_period_s',
            0.05,
            'servo advance period [s] between bus transfers',
            0.001,
            1.0,
        )
        diagnostics = declare_float(
            self, 'diagnostics_period_s', 1.0, '/diagnostics period [s]', 0.05, 60.0
        )
        declare_bool(
            self,
            'fault_no_response',
            False,
            'fault injection: the terminal answers on neither bus',
            read_only=False,
        )
        declare_bool(
            self, 'fault_stuck', False, 'fault injection: the joint does not move', read_only=False
        )
        declare_float(
            self,
            'fault_drift_rad_s',
            0.0,
            'fault injection: encoder drift rate [rad/s]',
            -1.0,
            1.0,
            read_only=False,
        )
        declare_string(
            self,
            'fault_dead_bus',
            '',
            "fault injection: dead bus, '' (none), 'a', 'b' or 'ab' (both)",
            read_only=False,
        )
        declare_string(
            self,
            'fault_word_error_bus',
            '',
            "fault injection: word errors in the answers on bus '' (none), 'a' or 'b'",
            read_only=False,
        )
        declare_string(
            self,
            'fault_word_error_kind',
            'parity',
            "fault injection: 'parity' (last word's parity bit) or 'sync' (status "
            'word sent with a data sync)',
            read_only=False,
        )
        declare_int(
            self,
            'fault_word_error_every',
            1,
            'fault injection: every n-th answer on that bus has the word error',
            1,
            1000,
            read_only=False,
        )
        return JointControllerConfig(joint_index, initial, servo, update, diagnostics)

    def _apply_faults(self, values: dict[str, object]) -> None:
        """Validate then apply the fault parameters (ConfigError names a bad one)."""
        link = LinkFaults(
            bool(values['fault_no_response']),
            str(values['fault_dead_bus']),
            str(values['fault_word_error_bus']),
            str(values['fault_word_error_kind']),
            values['fault_word_error_every'],
        )
        servo = ServoFaultInjection(
            bool(values['fault_stuck']), float(values['fault_drift_rad_s'])
        )
        self.servo.advance_to(self._now_s())
        self.terminal.set_faults(link)
        self.servo.set_injection(servo)

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in _FAULT_PARAMETERS}
        changed = False
        for parameter in parameters:
            if parameter.name in values:
                values[parameter.name] = parameter.value
                changed = True
        if not changed:
            return SetParametersResult(successful=True)
        try:
            self._apply_faults(values)
        except (ConfigError, LinkConfigError, TypeError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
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
        level = (
            'error' if self.servo.subsystem_fault() else ('warn' if faults or injected else 'ok')
        )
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
            f'{self.get_name()}: servo and remote terminal',
            f'joint{self.config.joint_index}',
            level,
            message,
            values,
        )
        self._diagnostics_pub.publish(diagnostic_array(now.to_msg(), [status]))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_joint_sim joint_controller`."""
    argv = sys.argv if args is None else args
    return run_node(
        'joint_controller',
        lambda: JointControllerNode(joint_index_from_args(argv)),
        argv,
        START_ERRORS,
    )


if __name__ == '__main__':
    sys.exit(main())
