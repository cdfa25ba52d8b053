"""Simulated clock node (`ros2 run hrm_bringup sim_clock`): publishes /clock for the whole graph.

Every `publish_period_s` of wall (steady) time it publishes rosgraph_msgs/Clock with the
simulated time of the sim_clock core. `real_time_factor` (1.0 = wall clock) and `paused` can be
changed at run time (`ros2 param set /sim_clock real_time_factor 10.0`) without a time jump.
The node itself runs on the steady wall clock; it refuses use_sim_time:=true (it is the source).
/diagnostics (1 Hz wall) reports the factor, the simulated time and the publish rate achieved.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg

from hrm_bringup.sim_clock import MAX_REAL_TIME_FACTOR, SimClock, SimClockError
from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.node_main import run_node
from hrm_msgs_py.topics import CLOCK_TOPIC, DIAGNOSTICS_TOPIC


@dataclass(frozen=True)
class SimClockConfig:
    """Validated start-up parameters of the clock node."""

    real_time_factor: float
    publish_period_s: float
    start_paused: bool
    diagnostics_period_s: float
    max_step_sim_s: float = 0.0  # 0: no limit

    def __post_init__(self) -> None:
        if not 1e-4 <= self.publish_period_s <= 1.0:
            raise SimClockError('publish_period_s', self.publish_period_s, 'in [1e-4, 1] s')
        if not 0.05 <= self.diagnostics_period_s <= 60.0:
            raise SimClockError('diagnostics_period_s', self.diagnostics_period_s,
                                'in [0.05, 60] s')


def _float_descriptor(description: str, low: float, high: float,
                      read_only: bool) -> ParameterDescriptor:
    return ParameterDescriptor(
        description=description, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)])


def _wall_s() -> float:
    return time.monotonic()


class SimClockNode(Node):
    """Publisher of simulated time on /clock."""

    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('sim_clock', **node_kwargs)
        if self.get_parameter('use_sim_time').value:
            raise SimClockError('use_sim_time', True, 'false: the clock node is the time source')
        self.config = self._read_config()
        self.clock_core = SimClock(_wall_s(), self.config.real_time_factor,
                                   paused=self.config.start_paused,
                                   max_step_s=self.config.max_step_sim_s or math.inf)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, topic_qos(CLOCK_TOPIC))
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                      topic_qos(DIAGNOSTICS_TOPIC))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.published = 0
        self._published_at_diag = 0
        self._diag_wall_s = _wall_s()
        self.create_timer(self.config.publish_period_s, self._on_publish, clock=steady)
        self.create_timer(self.config.diagnostics_period_s, self._on_diagnostics, clock=steady)
        self._on_publish()
        self.get_logger().info(
            f'publishing {CLOCK_TOPIC} every {self.config.publish_period_s * 1e3:.1f} ms wall, '
            f'real-time factor {self.config.real_time_factor:g}'
            + (' (paused)' if self.config.start_paused else ''))

    def _read_config(self) -> SimClockConfig:
        rtf = self.declare_parameter('real_time_factor', 1.0, _float_descriptor(
            'simulated seconds per wall second (1.0 = wall clock); settable at run time',
            1e-3, MAX_REAL_TIME_FACTOR, read_only=False)).value
        period = self.declare_parameter('publish_period_s', 0.002, _float_descriptor(
            'wall time [s] between /clock messages', 1e-4, 1.0, read_only=True)).value
        start_paused = self.declare_parameter('start_paused', False, ParameterDescriptor(
            description='start with simulated time frozen (set paused:=false to run)',
            read_only=True)).value
        self.declare_parameter('paused', bool(start_paused), ParameterDescriptor(
            description='simulated time frozen; settable at run time', read_only=False))
        diagnostics = self.declare_parameter('diagnostics_period_s', 1.0, _float_descriptor(
            '/diagnostics period [s, wall]', 0.05, 60.0, read_only=True)).value
        max_step = self.declare_parameter('max_step_sim_s', 0.0, _float_descriptor(
            'largest advance of simulated time per /clock message [s] (0: none); when the '
            'clock runs late it then slows down instead of jumping', 0.0, 1.0,
            read_only=True)).value
        return SimClockConfig(float(rtf), float(period), bool(start_paused), float(diagnostics),
                              float(max_step))

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        wall_s = _wall_s()
        for parameter in parameters:
            try:
                if parameter.name == 'real_time_factor':
                    self.clock_core.set_real_time_factor(float(parameter.value), wall_s)
                elif parameter.name == 'paused':
                    if parameter.value:
                        self.clock_core.pause(wall_s)
                    else:
                        self.clock_core.resume(wall_s)
                elif parameter.name == 'use_sim_time' and parameter.value:
                    raise SimClockError('use_sim_time', True, 'false: this node is the source')
            except (SimClockError, TypeError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def now_sim_s(self) -> float:
        """Current simulated time [s]."""
        return self.clock_core.now_sim_s(_wall_s())

    def _on_publish(self) -> None:
        sim_ns = round(self.now_sim_s() * 1e9)
        self._clock_pub.publish(ClockMsg(clock=Time(nanoseconds=sim_ns).to_msg()))
        self.published += 1

    def _on_diagnostics(self) -> None:
        wall_s = _wall_s()
        rate_hz = (self.published - self._published_at_diag) / max(wall_s - self._diag_wall_s,
                                                                    1e-9)
        self._published_at_diag, self._diag_wall_s = self.published, wall_s
        expected_hz = 1.0 / self.config.publish_period_s
        status = DiagnosticStatus()
        status.level = DiagnosticStatus.OK if rate_hz >= 0.8 * expected_hz else (
            DiagnosticStatus.WARN)
        status.name = f'{self.get_name()}: simulated clock'
        status.hardware_id = CLOCK_TOPIC
        status.message = (f'rtf {self.clock_core.real_time_factor:g}'
                          + (' paused' if self.clock_core.paused else '')
                          + f', {rate_hz:.0f} Hz')
        status.values = [
            KeyValue(key='real_time_factor', value=f'{self.clock_core.real_time_factor:g}'),
            KeyValue(key='paused', value=str(self.clock_core.paused)),
            KeyValue(key='sim_time_s', value=f'{self.now_sim_s():.6f}'),
            KeyValue(key='publish_rate_hz', value=f'{rate_hz:.1f}'),
            KeyValue(key='expected_rate_hz', value=f'{expected_hz:.1f}'),
            KeyValue(key='published', value=str(self.published)),
        ]
        array = DiagnosticArray()
        array.header.stamp = Time(nanoseconds=round(self.now_sim_s() * 1e9)).to_msg()
        array.status = [status]
        self._diagnostics_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_bringup sim_clock` (on the events executor: steadier timer)."""
    return run_node('sim_clock', SimClockNode, args, {SimClockError: ('bad parameter', '')})


if __name__ == '__main__':
    sys.exit(main())
