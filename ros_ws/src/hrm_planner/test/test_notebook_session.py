"""Tests of hrm_planner.notebook_session: command validation, the task state machine and the
closed loop on an ideal rig (joints integrate the commanded velocity, measured every period)."""

from __future__ import annotations

import dataclasses
import math
import re
import secrets
import subprocess
import sys

import numpy as np
import pytest
import yaml

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.link_faults import LinkFaultConfig, LinkFaultInjector
from hrm_msgs_py.protocol.states import JointFault, RigState, TaskState
from hrm_msgs_py.protocol.udp import (
    Ack,
    EStop,
    Heartbeat,
    JointCommandSet,
    JointTelemetrySet,
    MessageType,
    Nak,
    ObstacleUpdate,
    Pause,
    Resume,
    Start,
    Status,
    Stop,
)
from hrm_msgs_py.topics import UDP_INSPECTION_TO_NOTEBOOK
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram, split_task_text
from hrm_planner.notebook_session import (
    CLEARANCE_CAP_M,
    NotebookSession,
    SessionConfig,
)
from hrm_planner.scenario import parse_scenario
from hrm_planner.task_planning import plan_rest, plan_task

KEY = bytes(range(32))
PERIOD_S = 0.05
PAPER_FREE = {
    'name': 'paper_free',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
    'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
    'joint_limits_deg': {3: [-165, -90], 4: [-120, 120], 5: [20, 165]},
    'max_joint_speed_deg_s': 2.0,
}
SHORT = {
    **PAPER_FREE,
    'name': 'short',
    'max_joint_speed_deg_s': 20.0,
    'q_target_deg': [0, -180, -130.0, -40.0, 30.0, 0, 90],
}
WITH_OBSTACLE = {
    **SHORT,
    'name': 'short_obstacle',
    'obstacles': [{'shape': 'sphere', 'radius_m': 0.1, 'position_m': [3.0, 3.0, 3.0]}],
}
FREE_7DOF = {
    'name': 'free_7dof',
    'max_joint_speed_deg_s': 20.0,
    'q_initial_deg': [3.546, 135.139, -106.752, 134.595, -56.451, -23.002, 98.311],
    'q_target_deg': [-12.798, 144.066, -191.791, 180.227, -49.585, -53.65, 150.228],
}


class Rig:
    """The rig as the notebook sees it: ideal joints that integrate the commanded velocity."""

    def __init__(self, q_deg: list[float]) -> None:
        self.q_rad = np.radians(q_deg)
        self.faults = [JointFault.NONE] * 7
        self.rig_state = RigState.RUN
        self.writer = DatagramWriter()
        self.last_command: JointCommandSet | None = None
        self.failed: set[int] = set()  # joints that no longer move (1-based)
        self.clears_isolated_fault = True

    def fail(self, joint: int, fault: JointFault) -> None:
        """Joint `joint` fails as the central controller reports it: its fault bit, FAULT."""
        self.faults[joint - 1] = fault
        self.failed.add(joint)
        self.rig_state = RigState.FAULT

    def telemetry(self, now_s: float) -> bytes:
        payload = JointTelemetrySet(
            now_s, tuple(self.q_rad), (0.0,) * 7, tuple(self.faults), self.rig_state
        )
        return self.writer.encode(payload, round(now_s * 1e9))

    def apply(self, datagrams: tuple[bytes, ...]) -> None:
        for data in datagrams:
            payload = decode_datagram(data, key=KEY).payload
            if isinstance(payload, JointCommandSet):
                self.last_command = payload
                isolated = all(payload.isolated_mask >> (j - 1) & 1 for j in self.failed)
                if (
                    self.rig_state is RigState.FAULT
                    and self.failed
                    and isolated
                    and (self.clears_isolated_fault)
                ):
                    self.rig_state = RigState.RUN  # the relay's RUN, cleared by the controller
                if self.rig_state is RigState.FAULT:
                    continue  # every joint held
                velocity = np.array(payload.velocities_rad_s)
                velocity[[j - 1 for j in self.failed]] = 0.0
                self.q_rad = self.q_rad + velocity * PERIOD_S


class Console:
    """Signs operator commands as the console does."""

    def __init__(self, key: bytes = KEY) -> None:
        self.writer = DatagramWriter(key=key)

    def send(self, payload: object, now_s: float = 0.0) -> bytes:
        return self.writer.encode(payload, round(now_s * 1e9))


def reply_of(outcome) -> Ack | Nak:
    """The one ACK/NAK of a command outcome."""
    assert len(outcome.replies) == 1
    return decode_datagram(outcome.replies[0]).payload


def statuses(datagrams: tuple[bytes, ...]) -> list[Status]:
    return [decode_datagram(d).payload for d in datagrams]


def load(
    session: NotebookSession,
    console: Console,
    scenario: dict,
    task_id: int,
    now_s: float = 0.0,
    chunk_bytes: int = 200,
    rest_now: bool = True,
) -> None:
    """Upload a scenario in small chunks and plan it in this thread (the node uses a worker);
    the plan of the rest after the prefix arrives at once unless `rest_now` is False."""
    text = yaml.safe_dump(scenario)
    request = None
    for chunk in split_task_text(task_id, text, chunk_bytes):
        outcome = session.on_operator_datagram(console.send(chunk, now_s), now_s)
        assert isinstance(reply_of(outcome), Ack), reply_of(outcome)
        assert session.state is TaskState.LOADING
        request = outcome.load or request
    assert request is not None and request.task_id == task_id
    plan = plan_task(request, session.planner_config)
    session.plan_ready(plan)
    if plan.prefix is not None and rest_now:  # the node's worker plans it after the prefix
        session.rest_ready(plan_rest(plan, session.planner_config))


def start(
    session: NotebookSession,
    scenario: dict,
    task_id: int,
    rig_state: RigState = RigState.RUN,
) -> tuple[Console, Rig]:
    """Load a task, give the session its first telemetry (the rig in `rig_state`) and START it
    at t = 0."""
    console = Console()
    load(session, console, scenario, task_id)
    rig = Rig(scenario['q_initial_deg'])
    rig.rig_state = rig_state
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(task_id)), 0.0)
    return console, rig


def run_loop(
    session: NotebookSession,
    rig: Rig,
    start_s: float,
    max_ticks: int,
    until: tuple[TaskState, ...] = (TaskState.SUCCEEDED, TaskState.FAILED, TaskState.STOPPED),
) -> tuple[float, list]:
    """Tick the session with the rig in the loop; returns the time and the commands sent."""
    now_s, commands = start_s, []
    for _ in range(max_ticks):
        session.on_telemetry_datagram(rig.telemetry(now_s), now_s)
        out = session.tick(now_s)
        rig.apply(out.to_inspection)
        commands.extend(decode_datagram(d, key=KEY).payload for d in out.to_inspection)
        now_s += PERIOD_S
        if session.state in until:
            break
    return now_s, commands


@pytest.fixture
def session() -> NotebookSession:
    return NotebookSession(KEY, SessionConfig())


def test_module_does_not_import_rclpy():
    """The session core is pure: importing it loads no rclpy."""
    code = (
        'import sys, hrm_planner.notebook_session; '
        'assert "rclpy" not in sys.modules, "rclpy imported"'
    )
    subprocess.run([sys.executable, '-c', code], check=True)


@pytest.mark.parametrize(
    'field, value',
    [
        ('control_period_s', 0.0),
        ('telemetry_timeout_s', 0.01),
        ('status_period_s', math.nan),
        ('command_lead_s', 2.0),
        ('operator_timeout_s', -1.0),
    ],
)
def test_config_rejects_bad_values(field, value):
    """A bad setting raises ConfigError naming the field."""
    with pytest.raises(ConfigError) as caught:
        SessionConfig(**{field: value})
    assert caught.value.parameter == field


def test_wrong_key_is_refused_and_changes_nothing(session):
    """A command signed with another key gets a NAK naming the tag; the state stays IDLE."""
    outcome = session.on_operator_datagram(Console(secrets.token_bytes(32)).send(EStop()), 0.0)
    nak = reply_of(outcome)
    assert isinstance(nak, Nak) and 'HMAC tag does not match' in nak.reason
    assert nak.refused_type == MessageType.ESTOP
    assert session.state is TaskState.IDLE and session.counters.tag_failures == 1


def test_replay_is_refused(session):
    """The same signed datagram twice: ACK then NAK 'replayed'; e-stop state from the first."""
    datagram = Console().send(Stop(9))
    first, second = (reply_of(session.on_operator_datagram(datagram, 0.0)) for _ in range(2))
    assert isinstance(first, Nak) and 'unknown task id 9' in first.reason
    assert isinstance(second, Nak) and 'replayed' in second.reason
    assert session.counters.replays == 1 and session.state is TaskState.IDLE


def test_corrupt_datagram_is_dropped_without_reply(session):
    """A datagram with a flipped bit fails its CRC: counted, no reply, no state change."""
    data = bytearray(Console().send(EStop()))
    data[5] ^= 0x01
    outcome = session.on_operator_datagram(bytes(data), 0.0)
    assert outcome.replies == () and session.counters.bad_datagrams == 1
    assert session.state is TaskState.IDLE


def test_commands_invalid_in_state_are_refused(session):
    """START before READY and PAUSE in READY are NAKed with the state named."""
    console = Console()
    load(session, console, SHORT, task_id=4)
    assert session.state is TaskState.READY
    nak = reply_of(session.on_operator_datagram(console.send(Pause(4)), 0.0))
    assert isinstance(nak, Nak) and 'not valid in state READY' in nak.reason
    nak = reply_of(session.on_operator_datagram(console.send(Start(5)), 0.0))
    assert isinstance(nak, Nak) and 'unknown task id 5 (the loaded task is 4)' in nak.reason
    nak = reply_of(session.on_operator_datagram(console.send(Start(4)), 0.0))
    assert isinstance(nak, Nak) and 'no joint telemetry' in nak.reason
    assert session.state is TaskState.READY


def test_malformed_scenario_is_refused_naming_the_field(session):
    """A scenario with a bad field: the last chunk is NAKed with the field, the task FAILED."""
    bad = {**SHORT, 'q_initial_deg': [0, 1, 2]}
    outcome = session.on_operator_datagram(
        Console().send(split_task_text(3, yaml.safe_dump(bad))[0]), 0.0
    )
    nak = reply_of(outcome)
    assert isinstance(nak, Nak) and 'q_initial_deg' in nak.reason
    assert session.state is TaskState.FAILED and session.fault.startswith('refused:')


def test_scenario_text_the_yaml_loader_fails_on_is_refused(session):
    """YAML on which PyYAML raises ValueError ('!!int 9.5'): NAKed as a malformed scenario, the
    task FAILED (found by fuzzing: the ValueError escaped the session)."""
    chunk = split_task_text(3, 'name: x\nq_initial_deg: !!int 9.5\n')[0]
    nak = reply_of(session.on_operator_datagram(Console().send(chunk), 0.0))
    assert isinstance(nak, Nak) and 'malformed scenario' in nak.reason
    assert 'not valid YAML' in nak.reason and session.state is TaskState.FAILED


def test_unsafe_task_is_refused_before_motion(session):
    """A target outside the limits: planning refuses, the session is FAILED with 'refused:'."""
    load(session, Console(), {**SHORT, 'q_target_deg': [0, -180, -80, -40, 30, 0, 90]}, 6)
    assert session.state is TaskState.FAILED
    assert session.fault.startswith('refused:') and 'outside the joint limits' in session.fault


def test_start_refused_when_arm_is_elsewhere(session):
    """START with the measured arm 5 deg from q_initial on joint 4 is NAKed naming joint 4."""
    console = Console()
    load(session, console, SHORT, 2)
    rig = Rig([0, -180, -136.93, -69.31, 24.57, 0, 90])
    session.on_telemetry_datagram(rig.telemetry(1.0), 1.0)
    nak = reply_of(session.on_operator_datagram(console.send(Start(2)), 1.0))
    assert isinstance(nak, Nak) and 'joints [4]' in nak.reason


def test_closed_loop_reaches_target_within_limits(session):
    """START is forwarded signed to the relay; on the ideal rig the task SUCCEEDS: speeds within
    the limit, end error under 10 mm, position command = measured + velocity * lead, locked
    joints at their locked angle."""
    console = Console()
    load(session, console, SHORT, 11)
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    outcome = session.on_operator_datagram(console.send(Start(11)), 0.0)
    assert isinstance(reply_of(outcome), Ack)
    forwarded = decode_datagram(outcome.to_inspection[0], key=KEY)
    assert forwarded.payload == Start(11) and forwarded.tag_verified
    q_before = rig.q_rad.copy()
    _, commands = run_loop(session, rig, 0.0, 2000)
    assert session.state is TaskState.SUCCEEDED
    assert session.end_error_m < 0.01
    speed_limit = math.radians(SHORT['max_joint_speed_deg_s'])
    speeds = np.array([c.velocities_rad_s for c in commands])
    assert np.abs(speeds).max() <= speed_limit * (1 + 1e-9)
    first = commands[0]
    expected = q_before + np.array(first.velocities_rad_s) * session.config.command_lead_s
    for joint, angle in session.scenario.locked_joints_rad.items():
        expected[joint - 1] = angle
    np.testing.assert_allclose(first.positions_rad, expected, atol=1e-12)
    tool = session.planner.kinematics.tool_position_at(rig.q_rad)
    assert np.linalg.norm(tool - session.planner.goal_tool_m) < 0.01


def test_stale_telemetry_holds_and_recovers(session):
    """No telemetry for 4 periods: the session holds (last measured q, zero velocity) and says
    so; with telemetry back it tracks again without losing the task."""
    _, rig = start(session, SHORT, 12)
    now_s, _ = run_loop(session, rig, 0.0, 20)
    held = rig.q_rad.copy()
    session.on_telemetry_datagram(rig.telemetry(now_s), now_s)
    task_time = session.task_time_s
    for k in range(1, 5):
        out = session.tick(now_s + k * PERIOD_S)
        command = decode_datagram(out.to_inspection[0], key=KEY).payload
        if k >= 4:  # older than the 0.15 s timeout
            assert command.velocities_rad_s == (0.0,) * 7
            np.testing.assert_allclose(command.positions_rad, held, atol=1e-12)
            assert 'stale' in session.fault and out.step is None
    assert session.task_time_s == pytest.approx(task_time + 3 * PERIOD_S)
    run_loop(session, rig, now_s + 5 * PERIOD_S, 3)
    assert session.state is TaskState.RUNNING and session.fault == ''


@pytest.mark.parametrize('fault', [JointFault.TRACKING_ERROR, JointFault.OFFLINE])
def test_failed_joint_on_a_7dof_task_is_isolated_and_the_rest_finish(session, fault):
    """Joint 2 fails mid-motion of a free 7-DOF task (stuck, or declared offline) and the rig
    faults: the session locks it where it failed, isolates it in every command from then on,
    holds while the rig reports FAULT, and once the rig runs again (the isolation clears the
    fault) the six other joints reach the target: SUCCEEDED, saying so."""
    _, rig = start(session, FREE_7DOF, 21)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    angle_2 = rig.q_rad[1]
    rig.fail(2, fault)
    now_s, commands = run_loop(session, rig, now_s, 2000)
    assert session.state is TaskState.SUCCEEDED, session.fault
    assert session.fault == 'reached the target tool position with failed joints [2]'
    assert session.counters.failed_joints == [2] and rig.q_rad[1] == angle_2
    assert all(
        c.isolated_mask == 0b10 and c.positions_rad[1] == angle_2 and c.velocities_rad_s[1] == 0.0
        for c in commands
    )
    assert commands[0].velocities_rad_s == (0.0,) * 7  # held while the rig reported FAULT
    tool = session.planner.kinematics.tool_position_at(rig.q_rad)
    assert np.linalg.norm(tool - session.planner.goal_tool_m) < 0.01


def test_rig_that_keeps_its_fault_after_the_isolation_fails_the_task(session):
    """The isolated joint's FAULT never clears: FAILED after rig_run_timeout_s, saying so."""
    _, rig = start(session, FREE_7DOF, 22)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    rig.clears_isolated_fault = False
    rig.fail(2, JointFault.TRACKING_ERROR)
    fault_s = now_s
    now_s, commands = run_loop(session, rig, now_s, 100)
    assert session.state is TaskState.FAILED
    assert session.fault == (
        'the rig did not clear its fault within 2 s of isolating joints [2] (it reports FAULT)'
    )
    assert now_s - fault_s == pytest.approx(2.1, abs=0.06)
    assert all(c.velocities_rad_s == (0.0,) * 7 for c in commands)


def test_paper_task_with_joint_4_failed_mid_motion_is_refused_with_the_reason(session):
    """Joint 4 stuck 10 s into the paper task (air-bearing table): joints 3 and 5 alone cannot
    bring the tool to the target with joint 4 locked there, so the task is STOPPED with a
    reason naming the joint, its angle, the working joints and the closest reachable error;
    joint 4 is not isolated (the rig keeps its fault and holds every joint)."""
    _, rig = start(session, PAPER_FREE, 23)
    now_s, _ = run_loop(session, rig, 0.0, 200)
    angle_4 = math.degrees(rig.q_rad[3])
    rig.fail(4, JointFault.TRACKING_ERROR)
    now_s, commands = run_loop(session, rig, now_s, 3)
    assert session.state is TaskState.STOPPED
    match = re.fullmatch(
        r'joint 4 failed \(TRACKING_ERROR\) at (-?\d+\.\d) deg: the target is '
        r'out of reach of joints 3, 5 \(closest (\d+\.\d) mm\): task '
        r'infeasible, holding',
        session.fault,
    )
    assert match, session.fault
    assert float(match[1]) == pytest.approx(angle_4, abs=0.05)
    assert float(match[2]) > 1000 * session.scenario.goal_tolerance_m
    assert all(c.isolated_mask == 0 and c.velocities_rad_s == (0.0,) * 7 for c in commands)
    run_loop(session, rig, now_s, 3, until=())
    assert rig.rig_state is RigState.FAULT and session.state is TaskState.STOPPED


def test_two_joints_failing_at_once_lose_a_task_dimension(session):
    """Joints 4 and 5 fail together on the table: joint 3 alone spans 1 of the 2 task
    dimensions: STOPPED naming both joints."""
    _, rig = start(session, SHORT, 13)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    rig.fail(4, JointFault.TRACKING_ERROR)
    rig.fail(5, JointFault.ENCODER)
    run_loop(session, rig, now_s, 3)
    assert session.state is TaskState.STOPPED
    assert re.fullmatch(
        r'joint 4 failed \(TRACKING_ERROR\) at -?\d+\.\d deg, joint 5 failed '
        r'\(ENCODER\) at -?\d+\.\d deg: the remaining 1 joints span 1 task '
        r'dimensions of 2: task infeasible, holding',
        session.fault,
    ), session.fault
    assert session.counters.failed_joints == [4, 5]


def test_pause_holds_and_resume_continues(session):
    """PAUSE: hold commands at the paused position, task clock frozen; RESUME tracks again."""
    console, rig = start(session, SHORT, 14)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Pause(14)), now_s)), Ack)
    paused_q, task_time = rig.q_rad.copy(), session.task_time_s
    now_s, commands = run_loop(session, rig, now_s, 10)
    assert all(c.velocities_rad_s == (0.0,) * 7 for c in commands)
    np.testing.assert_allclose(rig.q_rad, paused_q)
    assert session.task_time_s == task_time and session.state is TaskState.PAUSED
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Resume(14)), now_s)), Ack)
    run_loop(session, rig, now_s, 2000)
    assert session.state is TaskState.SUCCEEDED


def test_an_overtaken_operator_command_is_refused_not_applied_late(session):
    """A PAUSE delivered after the RESUME the console sent after it (reordered on the link) is
    refused as a replay: the task keeps running, as the operator's last command says."""
    console, rig = start(session, SHORT, 15)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    pause, resume = console.send(Pause(15)), console.send(Resume(15))
    assert isinstance(reply_of(session.on_operator_datagram(resume, now_s)), Nak)  # not paused
    late = reply_of(session.on_operator_datagram(pause, now_s))
    assert isinstance(late, Nak) and 'replayed' in late.reason
    assert session.state is TaskState.RUNNING and session.counters.replays == 1


def test_estop_from_running_forwards_to_the_rig(session):
    """E-STOP while running: ESTOPPED, an ESTOP datagram (signed) goes to the inspection,
    no more joint commands."""
    console, rig = start(session, SHORT, 15)
    now_s, _ = run_loop(session, rig, 0.0, 5)
    outcome = session.on_operator_datagram(console.send(EStop()), now_s)
    assert isinstance(reply_of(outcome), Ack) and session.state is TaskState.ESTOPPED
    forwarded = decode_datagram(outcome.to_inspection[0], key=KEY)
    assert isinstance(forwarded.payload, EStop) and forwarded.tag_verified
    session.on_telemetry_datagram(rig.telemetry(now_s), now_s)
    assert session.tick(now_s).to_inspection == ()


def test_obstacle_update_and_status_fields(session):
    """OBSTACLE_UPDATE in RUNNING moves the planner's obstacle; STATUS carries the true
    clearance; index out of range is NAKed."""
    console, rig = start(session, WITH_OBSTACLE, 16)
    now_s, _ = run_loop(session, rig, 0.0, 4)
    update = ObstacleUpdate(16, 0, (2.0, 2.0, 2.0), (0.0, 0.0, 0.0))
    assert isinstance(reply_of(session.on_operator_datagram(console.send(update), now_s)), Ack)
    np.testing.assert_allclose(
        session.planner.obstacles[0].position_at(session.task_time_s), (2.0, 2.0, 2.0)
    )
    bad = ObstacleUpdate(16, 3, (2.0, 2.0, 2.0), (0.0, 0.0, 0.0))
    nak = reply_of(session.on_operator_datagram(console.send(bad), now_s))
    assert isinstance(nak, Nak) and 'out of range' in nak.reason
    session.on_telemetry_datagram(rig.telemetry(now_s), now_s)
    out = session.tick(now_s)
    [status] = statuses(out.to_console) or [session.status()]
    assert 0.0 < status.min_clearance_m < CLEARANCE_CAP_M
    assert status.min_clearance_m == pytest.approx(out.min_clearance_m, abs=1.0)


def test_status_on_change_and_at_its_period(session):
    """STATUS goes out on every state change and every status period, not on every tick."""
    sent = [len(session.tick(k * PERIOD_S).to_console) for k in range(9)]
    assert sent == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    session.on_operator_datagram(Console().send(EStop()), 0.45)
    [status] = statuses(session.tick(0.46).to_console)
    assert status.state is TaskState.ESTOPPED and status.fault == 'e-stop by the operator'
    assert status.min_clearance_m == CLEARANCE_CAP_M


def test_out_of_order_telemetry_is_dropped(session):
    """Telemetry stamped before the latest kept one is counted and ignored."""
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(2.0), 2.0)
    rig.q_rad = rig.q_rad + 0.1
    session.on_telemetry_datagram(rig.telemetry(1.0), 2.05)
    assert session.counters.out_of_order_telemetry == 1
    np.testing.assert_allclose(session.telemetry.positions_rad, np.radians(SHORT['q_initial_deg']))


def test_duplicate_telemetry_does_not_make_the_measurement_look_fresh(session):
    """The same telemetry datagram again later is counted and ignored: its age keeps growing."""
    rig = Rig(SHORT['q_initial_deg'])
    data = rig.telemetry(1.0)
    session.on_telemetry_datagram(data, 1.0)
    session.on_telemetry_datagram(data, 1.2)
    assert session.counters.duplicate_telemetry == 1
    assert session.telemetry_age_s(1.2) == pytest.approx(0.2)


@pytest.mark.parametrize(
    'faults',
    [
        LinkFaultConfig(duplicate_fraction=0.2, seed=1),
        LinkFaultConfig(reorder_fraction=0.2, seed=2),
        LinkFaultConfig(corrupt_fraction=0.2, seed=3),
        LinkFaultConfig(loss_fraction=0.2, seed=4),
    ],
    ids=['duplicate', 'reorder', 'corrupt', 'loss'],
)
def test_link_faults_on_telemetry_never_step_on_an_older_measurement(session, faults):
    """With 20 % duplication, reordering, corruption or loss on the telemetry link the loop
    only ever takes newer measurements, counts what it refused as the fault injected, and the
    task still SUCCEEDS."""
    _, rig = start(session, SHORT, 15)
    injector = LinkFaultInjector(UDP_INSPECTION_TO_NOTEBOOK, faults)
    now_s, newest_s = PERIOD_S, 0.0
    for _ in range(2000):
        for data in injector.apply(rig.telemetry(now_s)):
            session.on_telemetry_datagram(data, now_s)
            assert session.telemetry.sim_time_s >= newest_s
            newest_s = session.telemetry.sim_time_s
        rig.apply(session.tick(now_s).to_inspection)
        now_s += PERIOD_S
        if session.state is not TaskState.RUNNING:
            break
    assert session.state is TaskState.SUCCEEDED and session.end_error_m < 0.01
    counts, counters = injector.counts, session.counters
    assert counts.dropped + counts.duplicated + counts.reordered + counts.corrupted >= 5
    assert counters.duplicate_telemetry == counts.duplicated
    assert counters.out_of_order_telemetry == counts.reordered - counts.held
    assert (
        counters.link_errors['telemetry:CrcError'] == counters.bad_telemetry == (counts.corrupted)
    )


def test_scenario_fixture_parses():
    """The inline scenarios are valid scenario-format data."""
    for data in (PAPER_FREE, SHORT, WITH_OBSTACLE):
        assert parse_scenario(data).name == data['name']


def test_waits_for_the_rig_to_run(session):
    """After START the session holds until the rig reports RUN (a start-up FAULT is cleared by
    the RUN that the command stream brings), then steps; a FAULT after that fails the task."""
    _, rig = start(session, SHORT, 17, RigState.FAULT)
    now_s, commands = run_loop(session, rig, 0.0, 5)
    assert session.state is TaskState.RUNNING and session.counters.steps == 0
    assert all(c.velocities_rad_s == (0.0,) * 7 for c in commands)
    rig.rig_state = RigState.RUN
    now_s, _ = run_loop(session, rig, now_s, 5)
    assert session.counters.steps == 5
    rig.rig_state = RigState.FAULT
    run_loop(session, rig, now_s, 1)
    assert session.state is TaskState.FAILED and session.fault == 'the rig reports a fault'


def test_rig_that_never_runs_fails_the_task(session):
    """A rig stuck in WATCHDOG_HOLD: FAILED after rig_run_timeout_s, naming the state."""
    _, rig = start(session, SHORT, 18, RigState.WATCHDOG_HOLD)
    run_loop(session, rig, 0.0, 100)
    assert session.state is TaskState.FAILED and 'WATCHDOG_HOLD' in session.fault
    assert session.counters.steps == 0


# ---- operator deadman (HEARTBEAT) -----------------------------------------------------------

SLOW = {**SHORT, 'name': 'slow', 'max_joint_speed_deg_s': 5.0}  # ~7 s of motion
"""Long enough to stay RUNNING through the deadman's timeouts."""


def tick_range(session: NotebookSession, rig: Rig, ticks: range, operator=lambda k: None) -> list:
    """Tick at k * PERIOD_S for each k with the rig in the loop; after each tick (the lockstep
    order: an instant's timers first, then its messages) the datagram operator(k) returns, if
    any, goes to the session. Returns the tick outputs."""
    outputs = []
    for k in ticks:
        now_s = k * PERIOD_S
        session.on_telemetry_datagram(rig.telemetry(now_s), now_s)
        out = session.tick(now_s)
        rig.apply(out.to_inspection)
        outputs.append(out)
        datagram = operator(k)
        if datagram is not None:
            outcome = session.on_operator_datagram(datagram, now_s)
            assert outcome.accepted and outcome.replies == (), outcome.log
    return outputs


def heartbeats(console: Console, task_id: int, last_k: int, every: int = 5):
    """operator(k) of tick_range: a HEARTBEAT every `every` ticks (0.25 s) up to tick last_k."""
    return lambda k: (
        console.send(Heartbeat(task_id), k * PERIOD_S) if k % every == 0 and k <= last_k else None
    )


def test_deadman_armed_by_the_first_heartbeat_pauses_exactly_after_the_timeout(session):
    """Heartbeats (not ACKed, counted) up to t = 1.0 s: RUNNING through t = 2.0 s, PAUSED at
    the first tick more than operator_timeout_s (1 s) after the last one, holding, with the
    fault in STATUS; the arm does not move after the pause."""
    console, rig = start(session, SLOW, 21)
    assert not session.deadman_armed
    tick_range(session, rig, range(1, 41), heartbeats(console, 21, last_k=20))
    assert session.state is TaskState.RUNNING and session.deadman_armed
    counters = session.counters
    assert counters.heartbeats == 4 and counters.acks == counters.operator_datagrams - 4
    [out] = tick_range(session, rig, range(41, 42))
    assert session.state is TaskState.PAUSED and not session.deadman_armed
    assert session.fault == 'operator link lost: no heartbeat for 1.05 s: holding'
    assert session.counters.deadman_pauses == 1
    [status] = statuses(out.to_console)
    assert status.state is TaskState.PAUSED and status.fault == session.fault
    held = rig.q_rad.copy()
    outputs = tick_range(session, rig, range(42, 60))
    commands = [decode_datagram(d, key=KEY).payload for o in outputs for d in o.to_inspection]
    assert len(commands) == 18 and all(c.velocities_rad_s == (0.0,) * 7 for c in commands)
    np.testing.assert_allclose(rig.q_rad, held)


@pytest.mark.parametrize('operator_timeout_s', [1.0, 0.0])
def test_no_deadman_without_heartbeats_or_when_disabled(operator_timeout_s):
    """No heartbeat at all (a console that sends none), or operator_timeout_s = 0 with
    heartbeats: 3 s without operator datagrams and the task RUNNING on to SUCCEEDED."""
    session = NotebookSession(KEY, SessionConfig(operator_timeout_s=operator_timeout_s))
    console, rig = start(session, SLOW, 22)
    operator = heartbeats(console, 22, last_k=5) if operator_timeout_s == 0.0 else (lambda k: None)
    tick_range(session, rig, range(1, 61), operator)
    assert session.state is TaskState.RUNNING and not session.deadman_armed
    run_loop(session, rig, 61 * PERIOD_S, 2000)
    assert session.state is TaskState.SUCCEEDED and session.counters.deadman_pauses == 0


def test_heartbeats_keep_the_task_running_to_the_end(session):
    """A heartbeat every 0.25 s: the task never pauses and SUCCEEDS."""
    console, rig = start(session, SLOW, 23)
    tick_range(session, rig, range(1, 400), heartbeats(console, 23, last_k=10**6))
    assert session.state is TaskState.SUCCEEDED and session.counters.deadman_pauses == 0
    assert session.counters.heartbeats >= 20


def test_a_refused_heartbeat_does_not_feed_the_deadman(session):
    """After the first heartbeat (t = 0.25 s), heartbeats with a wrong tag, replayed and for
    another task are NAKed naming HEARTBEAT and counted: the task pauses 1 s after the first."""
    console, rig = start(session, SLOW, 24)
    first = console.send(Heartbeat(24), 0.25)
    refused = {
        10: Console(secrets.token_bytes(32)).send(Heartbeat(24), 0.5),
        15: first,
        20: console.send(Heartbeat(25), 1.0),
    }
    naks = []

    def operator(k: int) -> bytes | None:
        if k == 5:
            return first
        if k in refused:
            naks.append(reply_of(session.on_operator_datagram(refused[k], k * PERIOD_S)))
        return None

    tick_range(session, rig, range(1, 26), operator)
    assert session.state is TaskState.RUNNING
    assert [type(n) for n in naks] == [Nak] * 3
    assert all(n.refused_type == MessageType.HEARTBEAT for n in naks)
    assert 'HMAC tag' in naks[0].reason and 'replayed' in naks[1].reason
    assert 'unknown task id 25' in naks[2].reason
    counters = session.counters
    assert (counters.heartbeats, counters.tag_failures, counters.replays) == (1, 1, 1)
    tick_range(session, rig, range(26, 27))
    assert session.state is TaskState.PAUSED and 'no heartbeat for 1.05 s' in session.fault


def test_resume_after_a_deadman_pause_continues_and_the_next_heartbeat_rearms(session):
    """A RESUME from another console (no heartbeats) resumes the paused task with the deadman
    disarmed: it runs on; a heartbeat arms it again and its silence pauses the task again."""
    console, rig = start(session, SLOW, 26)
    tick_range(session, rig, range(1, 27), heartbeats(console, 26, last_k=5))
    assert session.state is TaskState.PAUSED and session.counters.deadman_pauses == 1
    paused_task_time = session.task_time_s
    other = Console()
    ack = reply_of(session.on_operator_datagram(other.send(Resume(26), 1.3), 1.3))
    assert isinstance(ack, Ack) and ack.acked_type == MessageType.RESUME
    assert session.state is TaskState.RUNNING and session.fault == ''
    tick_range(session, rig, range(27, 67))  # 2 s without operator datagrams
    assert session.state is TaskState.RUNNING and not session.deadman_armed
    assert session.task_time_s > paused_task_time
    tick_range(session, rig, range(67, 68), lambda k: other.send(Heartbeat(26), k * PERIOD_S))
    assert session.deadman_armed
    tick_range(session, rig, range(68, 88))
    assert session.state is TaskState.RUNNING
    tick_range(session, rig, range(88, 89))
    assert session.state is TaskState.PAUSED and session.counters.deadman_pauses == 2


def test_an_operator_pause_disarms_the_deadman(session):
    """PAUSE by the operator disarms the deadman; a RESUME without heartbeats runs on."""
    console, rig = start(session, SLOW, 27)
    tick_range(session, rig, range(1, 6), heartbeats(console, 27, last_k=5))
    assert session.deadman_armed
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Pause(27)), 0.3)), Ack)
    assert not session.deadman_armed
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Resume(27)), 0.3)), Ack)
    tick_range(session, rig, range(6, 60))
    assert session.state is TaskState.RUNNING and session.counters.deadman_pauses == 0


def test_a_late_plan_of_the_rest_holds_at_commit_then_tracks_it(session):
    """READY comes with the prefix alone; when the rest is not planned by commit_s the session
    holds there (zero velocity, task clock stopped, the fault says why), then switches to it
    and finishes; a plan of the rest of another task is ignored."""
    console = Console()
    load(session, console, SHORT, 31, rest_now=False)
    assert session.state is TaskState.READY and session.plan.prefix is not None
    commit_s = session.plan.prefix.commit_s
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(31)), 0.0)
    now_s, _ = run_loop(session, rig, 0.0, round(commit_s / PERIOD_S) + 5)
    assert session.rest_due() and session.task_time_s == pytest.approx(commit_s)
    assert session.fault == 'waiting for the plan of the rest: holding'
    held = rig.q_rad.copy()
    now_s, commands = run_loop(session, rig, now_s, 3)
    assert all(c.velocities_rad_s == (0.0,) * 7 for c in commands)
    np.testing.assert_array_equal(rig.q_rad, held)
    rest = plan_rest(session.plan, session.planner_config)
    assert 'ignored' in session.rest_ready(dataclasses.replace(rest, task_id=99))[0]
    session.rest_ready(rest)
    assert not session.rest_due()
    run_loop(session, rig, now_s, 2000)
    assert session.state is TaskState.SUCCEEDED and session.fault == ''
    assert session.planner_time_s == pytest.approx(session.task_time_s - commit_s)


def test_start_sends_the_first_command_at_once(session):
    """The START's answer carries, after the START for the relay, a hold command at the
    measured position: the rig gets its first command in the instant of the instruction, not
    a control period later; READY's STATUS is due at once for the node to send."""
    console = Console()
    load(session, console, SHORT, 41)
    assert session.due_status(0.0) and not session.due_status(0.0)  # READY, then nothing due
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    outcome = session.on_operator_datagram(console.send(Start(41)), 0.0)
    start, first = (decode_datagram(d, key=KEY).payload for d in outcome.to_inspection)
    assert start == Start(41)
    assert isinstance(first, JointCommandSet) and first.velocities_rad_s == (0.0,) * 7
    np.testing.assert_allclose(first.positions_rad, rig.q_rad, atol=1e-12)


def _upload(session: NotebookSession, scenario: dict, task_id: int):
    """Upload a task without planning it: the request the node would plan (or retarget)."""
    console, request = Console(), None
    for chunk in split_task_text(task_id, yaml.safe_dump(scenario), 200):
        request = session.on_operator_datagram(console.send(chunk), 0.0).load or request
    assert request is not None
    return console, request


def test_vision_retarget_replaces_the_target_that_is_planned_run_and_judged(session):
    """The vision baseline's estimate becomes the task's target before planning; the arm then
    ends at the estimate, and the session judges against it."""
    console, request = _upload(session, SHORT, 31)
    estimate = np.array(request.scenario.q_target_rad) + np.radians([0, 0, 0.2, -0.1, 0.1, 0, 0])
    retargeted = session.retarget(31, estimate)
    assert retargeted is not None and np.array_equal(retargeted.scenario.q_target_rad, estimate)
    assert session.scenario is retargeted.scenario
    assert session.retarget(30, estimate) is None  # another task's estimate: nothing changes
    plan = plan_task(retargeted, session.planner_config)
    session.plan_ready(plan)
    if plan.prefix is not None:
        session.rest_ready(plan_rest(plan, session.planner_config))
    assert session.retarget(31, estimate) is None  # planned already: too late to retarget
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(31)), 0.0)
    run_loop(session, rig, 0.0, 4000)
    assert session.state is TaskState.SUCCEEDED
    moving = [j - 1 for j in request.scenario.moving_joints]
    assert np.max(np.abs(rig.q_rad[moving] - estimate[moving])) < math.radians(0.5)


def test_a_task_without_a_target_estimate_is_refused_with_the_reason(session):
    _console, _request = _upload(session, SHORT, 32)
    assert session.refuse_load(31, 'refused: vision: no marks') == ()  # not the loading task
    assert session.state is TaskState.LOADING
    log = session.refuse_load(32, 'refused: vision: the mark points are not all seen')
    assert session.state is TaskState.FAILED and 'not all seen' in session.fault and log
    assert session.retarget(32, np.zeros(7)) is None
