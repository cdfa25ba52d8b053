"""Lockstep clock node (`ros2 run hrm_bringup sim_clock`): grants simulated time on /clock.

The coordinator of hrm_msgs_py.lockstep: every node started with `use_sim_time:=true` joins it
(reports on /hrm/lockstep/report, admission on the latched /hrm/lockstep/roster), and /clock
only moves to the next instant once every message published so far has been processed and
every participant is done with the current instant. Simulated time therefore never outruns the
graph: a result is the same on any machine at any load.

Parameters: `real_time_factor` (1.0 = wall clock; 0 = unpaced, as fast as the graph goes;
settable at run time), `paused` (settable), `pause_at_s` (pause before the first instant at or
after it: a fault injected then lands at a known instant), `expected_participants` (node names
that must have joined before time starts: a deterministic start), `grace_s` (wall seconds a
participant may keep the graph waiting without a word before it is dropped and reported),
`start_settle_s`.
The node itself runs on the steady wall clock; it refuses use_sim_time:=true (it is the source).
/diagnostics every simulated `diagnostics_period_s` (and every wall second while the graph
waits): instant, factor set and achieved, grants, participants, who is waited on, who was
dropped and why.
"""

from __future__ import annotations

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.time import Time
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import String

from hrm_bringup.parameters import SIM_CLOCK
from hrm_bringup.sim_clock import Pacer
from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.diagnostics import (
    ERROR,
    LOCKSTEP_CLOCK_STATUS,
    OK,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.lockstep import LockstepCoordinator, LockstepError, Report, roster_to_json
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LOCKSTEP_REPORT_TOPIC,
    LOCKSTEP_ROSTER_TOPIC,
)

WATCH_PERIOD_S = 0.05  # wall period of pacing releases, grace checks and liveness


def _wall_s() -> float:
    return time.monotonic()


class SimClockNode(RigNode):
    """The lockstep coordinator: /clock grants, the roster, pacing, diagnostics."""

    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('sim_clock', **node_kwargs)
        if self.get_parameter('use_sim_time').value:
            raise ConfigError('use_sim_time', True, 'false: the clock node is the time source')
        rtf, paused, grace, expected, settle, diagnostics = self._read_parameters()
        self.pacer = Pacer(rtf, paused=paused)
        self.core = LockstepCoordinator(grace, expected)
        self.start_settle_s = settle
        self.pause_at_ns = -1
        self.diagnostics_period_ns = round(diagnostics * 1e9)
        self._next_diag_ns = 0
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, topic_qos(CLOCK_TOPIC))
        self._roster_pub = self.create_publisher(
            String, LOCKSTEP_ROSTER_TOPIC, topic_qos(LOCKSTEP_ROSTER_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self.create_subscription(
            String, LOCKSTEP_REPORT_TOPIC, self._on_report, topic_qos(LOCKSTEP_REPORT_TOPIC)
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._admitted_wall_s = _wall_s()
        self._run_started: tuple[float, float] | None = None  # (sim_s, wall_s) at first grant
        self._waiting_since_wall_s: float | None = None
        self._last_wait_diag_wall_s = 0.0
        self._bad_reports = 0
        self.reports = 0
        self._published_roster = -1
        self._publish_roster()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(WATCH_PERIOD_S, self._on_watch, clock=steady)
        self.get_logger().info(
            'lockstep clock: real-time factor '
            + ('max (unpaced)' if rtf == 0.0 else f'{rtf:g}')
            + (' (paused)' if paused else '')
            + (f', waiting for {sorted(expected)}' if expected else '')
        )

    def _read_parameters(self) -> tuple[float, bool, float, list[str], float, float]:
        values = declare(self, SIM_CLOCK, {'paused': lambda declared: declared['start_paused']})
        return (
            values['real_time_factor'],
            values['start_paused'],
            values['grace_s'],
            [n for n in values['expected_participants'] if n],
            values['start_settle_s'],
            values['diagnostics_period_s'],
        )

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            try:
                if parameter.name == 'pause_at_s':
                    self.pause_at_ns = (
                        -1 if parameter.value < 0 else round(float(parameter.value) * 1e9)
                    )
                elif parameter.name == 'real_time_factor':
                    self.pacer.set_real_time_factor(float(parameter.value))
                elif parameter.name == 'paused':
                    if parameter.value:
                        self.pacer.pause()
                    else:
                        self.pacer.resume()
                elif parameter.name == 'use_sim_time' and parameter.value:
                    raise ConfigError('use_sim_time', True, 'false: this node is the source')
            except (ConfigError, TypeError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    # ---- lockstep ----------------------------------------------------------------------------

    def _on_report(self, msg: String) -> None:
        try:
            report = Report.from_json(msg.data)
        except LockstepError as error:
            self._bad_reports += 1
            self.get_logger().warning(str(error), throttle_duration_sec=1.0)
            return
        self.reports += 1
        self.core.on_report(report, _wall_s())
        self._advance()

    def _publish_roster(self) -> None:
        if self._published_roster != self.core.roster_version:
            self._published_roster = self.core.roster_version
            self._roster_pub.publish(String(data=roster_to_json(self.core.roster())))

    def _advance(self) -> None:
        """Grant every instant that is ready and released."""
        core = self.core
        while True:
            if core.admit_pending():
                self._admitted_wall_s = _wall_s()
            self._publish_roster()
            wall_s = _wall_s()
            instant_ns = core.next_grant(self._next_diag_ns, wall_s)
            if instant_ns is None:
                self._note_waiting(wall_s)
                return
            if core.granted_ns is None and wall_s - self._admitted_wall_s < self.start_settle_s:
                return
            if 0 <= self.pause_at_ns <= instant_ns:
                self.set_parameters(
                    [Parameter('paused', value=True), Parameter('pause_at_s', value=-1.0)]
                )
                self.get_logger().info(f'paused before {instant_ns * 1e-9:.6f} s (pause_at_s)')
                self._publish_diagnostics()
                return
            release = self.pacer.release_wall_s(instant_ns * 1e-9, wall_s)
            if release is None or release > wall_s:
                return  # the watch timer releases it
            self._waiting_since_wall_s = None
            self._clock_pub.publish(ClockMsg(clock=Time(nanoseconds=instant_ns).to_msg()))
            core.granted(instant_ns)
            if self._run_started is None:
                self._run_started = (instant_ns * 1e-9, wall_s)
            if instant_ns >= self._next_diag_ns:
                self._next_diag_ns = instant_ns + self.diagnostics_period_ns
                self._publish_diagnostics()

    def _note_waiting(self, wall_s: float) -> None:
        if self._waiting_since_wall_s is None:
            self._waiting_since_wall_s = wall_s

    def _on_watch(self) -> None:
        wall_s = _wall_s()
        for dropped in self.core.check_grace(wall_s):
            self.get_logger().error(f'dropped {dropped.name} from the lockstep: {dropped.reason}')
        self._advance()
        waiting = self._waiting_since_wall_s
        if (
            waiting is not None
            and wall_s - waiting > 1.0
            and (wall_s - self._last_wait_diag_wall_s > 1.0)
        ):
            self._last_wait_diag_wall_s = wall_s
            self._publish_diagnostics()
            missing = sorted(self.core.expected - set(self.core.members))
            self.get_logger().warning(
                f'waiting {wall_s - waiting:.0f} s at {(self.core.granted_ns or 0) * 1e-9:.6f} s '
                'on '
                + (
                    f'{missing} to join'
                    if missing and self.core.granted_ns is None
                    else str(self.core.blocker())
                ),
                throttle_duration_sec=5.0,
            )

    # ---- diagnostics -------------------------------------------------------------------------

    def achieved_real_time_factor(self) -> float:
        """Simulated seconds granted per wall second since the first instant."""
        if self._run_started is None or self.core.granted_ns is None:
            return 0.0
        sim0, wall0 = self._run_started
        return (self.core.granted_ns * 1e-9 - sim0) / max(_wall_s() - wall0, 1e-9)

    def _publish_diagnostics(self) -> None:
        core = self.core
        missing = sorted(core.expected - set(core.members))
        blocker = (
            f'start: waiting for {missing}'
            if missing and core.granted_ns is None
            else (core.blocker())
        )
        waiting_s = (
            _wall_s() - self._waiting_since_wall_s
            if self._waiting_since_wall_s is not None
            else 0.0
        )
        level = ERROR if core.dropped else (WARN if waiting_s > 1.0 else OK)
        message = (
            'dropped: ' + ', '.join(sorted({d.name for d in core.dropped}))
            if core.dropped
            else f'waiting {waiting_s:.1f} s on {blocker}'
            if waiting_s > 1.0
            else f'{len(core.members)} participants'
        )
        rtf = self.pacer.real_time_factor
        values = {
            'sim_time_s': f'{(core.granted_ns or 0) * 1e-9:.6f}',
            'real_time_factor_set': 'max' if rtf == 0.0 else f'{rtf:g}',
            'real_time_factor_achieved': f'{self.achieved_real_time_factor():.3f}',
            'paused': str(self.pacer.paused),
            'grants': str(core.grants),
            'reports': str(self.reports),
            'participants': ' '.join(sorted(core.members)),
            'waiting_on': blocker or 'nothing',
            'waiting_wall_s': f'{waiting_s:.3f}',
            'bad_reports': str(self._bad_reports),
            'dropped_count': str(len(core.dropped)),
            'dropped': '; '.join(
                f'{d.name} at {d.instant_ns * 1e-9:.6f} s: {d.reason}' for d in core.dropped[-8:]
            )
            or 'none',
        }
        status = diagnostic_status(
            status_name(self.get_name(), LOCKSTEP_CLOCK_STATUS),
            CLOCK_TOPIC,
            level,
            message,
            values,
        )
        stamp = Time(nanoseconds=max(core.granted_ns or 0, 0)).to_msg()
        self._diagnostics_pub.publish(diagnostic_array(stamp, [status]))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_bringup sim_clock`."""
    return run_node('sim_clock', SimClockNode, args)


if __name__ == '__main__':
    sys.exit(main())
