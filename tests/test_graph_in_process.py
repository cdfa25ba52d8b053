"""In-process integration test: every node of the rig composed on one executor runs the paper's
task (a faster variant: 8 deg/s instead of 2, so it takes ~16 s of simulated time) through the
emulated 1553B and UDP links, driven by the operator console node; the trajectory recorded from
/joint_states is checked with the independent checker (trajectory_check: its own FK and coal
distances) and runner.PlanningChecker."""

from __future__ import annotations

import math
import secrets
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from hrm_bringup.demo_readback import BagContents, executed_trajectory
from hrm_bringup.sim_clock_node import SimClockNode
from hrm_console.console_node import OperatorConsoleNode
from hrm_ground_inspection.ground_inspection_node import GroundInspectionNode
from hrm_joint_sim.central_controller_node import CentralControllerNode
from hrm_joint_sim.joint_controller_node import JointControllerNode
from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import Ack, Start
from hrm_msgs_py.topics import JOINT_STATES_TOPIC
from hrm_msgs_py.udp_link import split_task_text
from hrm_planner.notebook_node import NotebookPlannerNode
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import load_scenario, parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

REPO = Path(__file__).resolve().parents[1]
SPEED_DEG_S = 8.0
PARTICIPANTS = [
    *(f'joint_controller_{j}' for j in range(1, 8)),
    'central_controller',
    'ground_inspection',
    'notebook_planner',
    'operator_console',
]


def _scenario_text() -> str:
    data = resolve_scenario(load_scenario(REPO / 'scenarios' / 'paper_fig4.yaml'))
    data['max_joint_speed_deg_s'] = SPEED_DEG_S
    data['name'] = 'paper_fig4_fast'
    return yaml.safe_dump(data, sort_keys=False)


def _spin_until(executor, predicate, timeout_s: float, what: str) -> None:
    """Spin every node on this thread (as a node's own main() does) until predicate()."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s:g} s waiting for {what}')
        executor.spin_once(timeout_sec=0.02)


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / 'operator.key'
    path.write_text(secrets.token_hex(32) + '\n')
    path.chmod(0o600)
    return path


def test_paper_task_through_the_links(key_file: Path):
    """paper_fig4 (8 deg/s) through every node, composed on one executor under the same
    lockstep as the process graph (unpaced): SUCCEEDED; the /joint_states trajectory keeps the
    limits and speeds, clears the obstacle (independent checker) and ends within 10 mm."""
    text = _scenario_text()
    scenario = parse_scenario(yaml.safe_load(text))
    q0 = [float(v) for v in scenario.q_initial_rad]
    speed = math.radians(SPEED_DEG_S)
    sim = [Parameter('use_sim_time', value=True)]
    context = Context()
    rclpy.init(context=context)
    nodes: list[Node] = []
    executor = make_executor(context)  # the events executor, as the nodes' own main() uses

    def wait(predicate, timeout_s: float, what: str) -> None:
        _spin_until(executor, predicate, timeout_s, what)

    try:
        clock = SimClockNode(
            context=context,
            parameter_overrides=[
                Parameter('real_time_factor', value=0.0),
                # One process serves every node: on a loaded host it may not heartbeat for seconds.
                Parameter('grace_s', value=60.0),
                Parameter('expected_participants', value=PARTICIPANTS),
            ],
        )
        nodes.append(clock)
        for joint in range(1, 8):
            nodes.append(
                JointControllerNode(
                    joint,
                    context=context,
                    parameter_overrides=[
                        *sim,
                        Parameter('initial_position_rad', value=q0[joint - 1]),
                        Parameter('speed_limit_rad_s', value=speed),
                    ],
                )
            )
        nodes.append(
            CentralControllerNode(
                context=context,
                parameter_overrides=[*sim, Parameter('initial_positions_rad', value=q0)],
            )
        )
        nodes.append(
            GroundInspectionNode(
                context=context,
                parameter_overrides=[
                    *sim,
                    Parameter('bag_path', value=''),
                    Parameter('key_file', value=str(key_file)),
                ],
            )
        )
        notebook = NotebookPlannerNode(
            context=context,
            parameter_overrides=[
                *sim,
                Parameter('key_file', value=str(key_file)),
                Parameter('telemetry_timeout_s', value=0.5),
            ],
        )
        nodes.append(notebook)
        # Driven by this test between spins, not by its own command loop: it reports to the
        # clock after its callbacks, like every other node.
        console = OperatorConsoleNode(
            bytes.fromhex(key_file.read_text()),
            context=context,
            parameter_overrides=sim,
            manual_report=False,
        )
        nodes.append(console)
        recorder = Node('joint_state_recorder', context=context, parameter_overrides=sim)
        nodes.append(recorder)
        samples: list[tuple[float, list[float], list[float]]] = []
        recorder.create_subscription(
            JointState,
            JOINT_STATES_TOPIC,
            lambda m: samples.append(
                (
                    header_stamp_s(m),
                    list(m.position),
                    list(m.velocity),
                )
            ),
            topic_qos(JOINT_STATES_TOPIC),
        )
        for node in nodes:
            executor.add_node(node)

        wait(console.link_ready, 30.0, 'the console <-> notebook link')
        wait(lambda: notebook.session.telemetry is not None, 30.0, 'joint telemetry')
        task_id = 77
        for chunk in split_task_text(task_id, text):
            sequence = console.send(chunk)
            wait(lambda s=sequence: s in console.replies, 20.0, 'ACK of a TASK_CHUNK')
            assert isinstance(console.replies[sequence], Ack), console.replies[sequence]
        wait(lambda: notebook.session.state is TaskState.READY, 60.0, 'READY')
        start_s = console.now_sim_s()
        sequence = console.send(Start(task_id))
        wait(lambda: sequence in console.replies, 20.0, 'ACK of START')
        assert isinstance(console.replies[sequence], Ack), console.replies[sequence]
        console.start_heartbeat(task_id)  # as `console run` does: the deadman is armed
        wait(
            lambda: notebook.session.state not in (TaskState.RUNNING,),
            240.0,
            'the end of the task',
        )
        console.stop_heartbeat()
        end_s = console.now_sim_s()
        wait(lambda: console.now_sim_s() > end_s + 0.5, 60.0, '0.5 s simulated after the end')
        assert notebook.session.state is TaskState.SUCCEEDED, notebook.session.fault
        counters = notebook.session.counters
        assert counters.heartbeats == console.heartbeats_sent > 40  # 4 per s of ~16 s
        assert counters.deadman_pauses == counters.naks == console.heartbeat_naks == 0
        assert clock.core.dropped == []
        central = next(n for n in nodes if isinstance(n, CentralControllerNode))
        assert sum(c['no_responses'] for c in central.core.bc.counts.values()) == 0
        assert central.core.counts['missed_frames'] == central.core.counts['overruns'] == 0
    finally:
        executor.shutdown(timeout_sec=5.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)

    t = np.array([s[0] for s in samples])
    order = np.argsort(t, kind='stable')
    contents = BagContents(
        {},
        t[order],
        np.array([s[1] for s in samples])[order],
        np.array([s[2] for s in samples])[order],
        start_s,
        None,
        end_s,
        0,
        0,
    )
    t_s, q_rad, deviations = executed_trajectory(contents, scenario)
    report = check_trajectory(resolve_scenario(scenario), t_s.tolist(), q_rad.tolist())
    assert not report.collision and report.joint_limit_violations == 0
    assert report.max_joint_speed_rad_s <= speed * 1.02, report.violations
    assert report.final_position_error_m < 0.010
    assert report.min_clearance_m > 0.0
    assert deviations['locked_joint_max_deviation_rad'] < 1e-5
    checker = PlanningChecker(scenario)
    assert min(checker.min_clearance_m(q, tt) for tt, q in zip(t_s, q_rad, strict=True)) > 0.0
