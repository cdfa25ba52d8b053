"""In-process test: lockstep clock, 7 joint controllers and the central controller on one
executor.

A test node, itself a lockstep participant, plays the ground inspection BC (ground joint
commands on ground bus A at 20 Hz simulated) and checks /joint_states and /diagnostics, then
injects faults at run time. Here, not in hrm_joint_sim/test: the lockstep clock is
hrm_bringup's, which depends on hrm_joint_sim.
"""

import math
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt32MultiArray

from hrm_bringup.sim_clock_node import SimClockNode
from hrm_joint_sim.central_controller_node import CentralControllerNode
from hrm_joint_sim.joint_controller_node import JointControllerNode
from hrm_msgs_py.conversions import header_stamp_s, segment_to_msg, topic_qos
from hrm_msgs_py.mil1553 import Bus, bc_segment
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.protocol.ground_bus import GroundJointCommands, ground_command_word
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC, GROUND_BUS_TOPIC, JOINT_STATES_TOPIC

RATE_RAD_S = math.radians(1.0)
SPEED_LIMIT_RAD_S = math.radians(2.0)
SIM = [Parameter('use_sim_time', value=True)]


class GroundFeeder(Node):
    """Plays ground inspection: sends a slow ramp as GroundJointCommands on ground bus A."""

    def __init__(self, context: Context) -> None:
        super().__init__('ground_feeder_test', context=context, parameter_overrides=SIM)
        self.node_time = NodeTime(self)
        self.pub = self.node_time.publisher(UInt32MultiArray, GROUND_BUS_TOPIC[Bus.A])
        self.states: list[tuple[float, JointState]] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.node_time.subscription(
            JointState, JOINT_STATES_TOPIC, lambda m: self.states.append((self.now_s(), m))
        )
        self.create_subscription(
            DiagnosticArray,
            DIAGNOSTICS_TOPIC,
            self.diagnostics.append,
            topic_qos(DIAGNOSTICS_TOPIC),
        )
        self.sequence = 0
        self.enabled = False
        self.start_s: float | None = None
        self.node_time.every(0.05, self._send, phase_s=0.025)

    def now_s(self) -> float:
        return self.node_time.now_s()

    def target(self, t: float) -> float:
        """Commanded angle of every joint at simulated time t."""
        return 0.0 if self.start_s is None else RATE_RAD_S * max(t - self.start_s, 0.0)

    def _send(self) -> None:
        now = self.now_s()
        if now <= 0.0 or not self.enabled:
            return
        if self.start_s is None:
            self.start_s = now
        self.sequence = (self.sequence + 1) & 0xFFFF
        message = GroundJointCommands(self.sequence, [self.target(now)] * 7, [RATE_RAD_S] * 7)
        self.pub.publish(
            segment_to_msg(
                bc_segment(ground_command_word(False, 1), message.to_words()),
                self.node_time.now_ns(),
            )
        )

    def status(self, name_part: str):
        """Latest diagnostic status whose name contains name_part."""
        for array in reversed(self.diagnostics):
            for status in array.status:
                if name_part in status.name:
                    return status
        return None


@pytest.fixture(scope='module')
def graph():
    """The composed graph; yields (feeder, joints, central, spin_until)."""
    context = Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    clock = SimClockNode(
        context=context,
        parameter_overrides=[
            # One process serves every node: on a loaded host it may not heartbeat for seconds.
            Parameter('grace_s', value=60.0),
            Parameter('real_time_factor', value=5.0),
            Parameter(
                'expected_participants',
                value=[
                    *(f'joint_controller_{i}' for i in range(1, 8)),
                    'central_controller',
                    'ground_feeder_test',
                ],
            ),
        ],
    )
    joints = [
        JointControllerNode(i, context=context, parameter_overrides=SIM) for i in range(1, 8)
    ]
    central = CentralControllerNode(context=context, parameter_overrides=SIM)
    feeder = GroundFeeder(context)
    nodes = [clock, *joints, central, feeder]
    for node in nodes:
        executor.add_node(node)

    def spin_until(predicate, wall_timeout_s: float) -> bool:
        deadline = time.monotonic() + wall_timeout_s
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            if predicate():
                return True
        return False

    try:
        assert spin_until(lambda: central.core.joints_online_mask() == 0x7F, 300.0)
        feeder.enabled = True
        yield feeder, joints, central, spin_until
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_joint_states_follow_the_ground_commands_within_limits(graph):
    """/joint_states (joint1..7) follow a 1 deg/s ramp closely, speeds within 2 deg/s."""
    feeder, _joints, central, spin_until = graph
    assert spin_until(
        lambda: (
            feeder.start_s is not None
            and feeder.states
            and feeder.states[-1][0] - feeder.start_s > 3.0
        ),
        300.0,
    )
    _t, last = feeder.states[-1]
    assert list(last.name) == [f'joint{i}' for i in range(1, 8)]
    stamp_s = header_stamp_s(last)
    for q in last.position:
        assert q == pytest.approx(feeder.target(stamp_s), abs=0.01)
    for _t, msg in feeder.states:
        assert all(abs(v) <= SPEED_LIMIT_RAD_S + 1e-9 for v in msg.velocity)
    assert central.core.rig_state.name == 'RUN'


def test_diagnostics_report_bus_utilization(graph):
    """The central controller's /diagnostics give a non-zero joint bus A utilization."""
    feeder, _joints, _central, spin_until = graph
    reports = len(feeder.diagnostics)
    assert spin_until(
        lambda: (
            sum(
                'central_controller: joint bus A' in s.name
                for a in feeder.diagnostics[reports:]
                for s in a.status
            )
            >= 2
        ),
        300.0,
    )
    values = _values(feeder.status('central_controller: joint bus A'))
    assert 0.005 < float(values['utilization']) < 0.08
    assert float(values['schedule_busiest_minor_frame_utilization']) == pytest.approx(0.0468)


def test_joint3_dead_on_a_retries_on_b_then_silent_faults_and_holds(graph):
    """Joint 3 bus A dead: retries on B, still tracking; silent on both: FAULT, arm held."""
    feeder, joints, central, spin_until = graph
    joints[2].set_parameters([Parameter('fault_dead_bus', value='a')])
    assert spin_until(
        lambda: (
            central.core.bc.counts[Bus.B]['retries'] >= 1 and central.core.bc.preferred[3] is Bus.B
        ),
        300.0,
    )
    count = len(feeder.states)
    assert spin_until(lambda: len(feeder.states) > count + 20, 300.0)
    _t, msg = feeder.states[-1]
    stamp_s = header_stamp_s(msg)
    assert msg.position[2] == pytest.approx(feeder.target(stamp_s), abs=0.01)
    assert central.core.rig_state.name == 'RUN'
    joints[2].set_parameters([Parameter('fault_no_response', value=True)])
    assert spin_until(
        lambda: (
            (s := feeder.status('central_controller: rig')) is not None
            and s.message.startswith('FAULT')
        ),
        300.0,
    )
    assert 'joint3 offline' in feeder.status('central_controller: rig').message
    count = len(feeder.states)
    assert spin_until(lambda: len(feeder.states) > count + 40, 300.0)
    _t, held = feeder.states[-1]
    assert all(abs(v) < 1e-6 for i, v in enumerate(held.velocity) if i != 2)
