"""Tests of hrm_planner.notebook_session: command validation, the task state machine and the
closed loop on an ideal rig (joints integrate the commanded velocity, measured every period)."""

from __future__ import annotations

import math
import secrets
import subprocess
import sys

import numpy as np
import pytest
import yaml

from hrm_msgs_py.link_faults import LinkFaultConfig, LinkFaultInjector
from hrm_msgs_py.rig_protocol import (
    Ack,
    EStop,
    JointCommandSet,
    JointFault,
    JointTelemetrySet,
    MessageType,
    Nak,
    ObstacleUpdate,
    Pause,
    Resume,
    RigState,
    Start,
    Status,
    Stop,
    TaskState,
)
from hrm_msgs_py.topics import UDP_INSPECTION_TO_NOTEBOOK
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram, split_task_text
from hrm_planner.notebook_session import (
    CLEARANCE_CAP_M,
    NotebookSession,
    SessionConfig,
    SessionError,
    plan_task,
)
from hrm_planner.scenario import parse_scenario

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
SHORT = {**PAPER_FREE, 'name': 'short', 'max_joint_speed_deg_s': 20.0,
         'q_target_deg': [0, -180, -130.0, -40.0, 30.0, 0, 90]}
WITH_OBSTACLE = {**SHORT, 'name': 'short_obstacle',
                 'obstacles': [{'shape': 'sphere', 'radius_m': 0.1,
                                'position_m': [3.0, 3.0, 3.0]}]}


class Rig:
    """The rig as the notebook sees it: ideal joints that integrate the commanded velocity."""

    def __init__(self, q_deg: list[float]) -> None:
        self.q_rad = np.radians(q_deg)
        self.faults = [JointFault.NONE] * 7
        self.rig_state = RigState.RUN
        self.writer = DatagramWriter()
        self.last_command: JointCommandSet | None = None

    def telemetry(self, now_s: float) -> bytes:
        payload = JointTelemetrySet(now_s, tuple(self.q_rad), (0.0,) * 7, tuple(self.faults),
                                    self.rig_state)
        return self.writer.encode(payload, round(now_s * 1e9))

    def apply(self, datagrams: tuple[bytes, ...]) -> None:
        for data in datagrams:
            payload = decode_datagram(data, key=KEY).payload
            if isinstance(payload, JointCommandSet):
                self.last_command = payload
                self.q_rad = self.q_rad + np.array(payload.velocities_rad_s) * PERIOD_S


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


def load(session: NotebookSession, console: Console, scenario: dict, task_id: int,
         now_s: float = 0.0, chunk_bytes: int = 200) -> None:
    """Upload a scenario in small chunks and plan it in this thread (the node uses a worker)."""
    text = yaml.safe_dump(scenario)
    request = None
    for chunk in split_task_text(task_id, text, chunk_bytes):
        outcome = session.on_operator_datagram(console.send(chunk, now_s), now_s)
        assert isinstance(reply_of(outcome), Ack), reply_of(outcome)
        assert session.state is TaskState.LOADING
        request = outcome.load or request
    assert request is not None and request.task_id == task_id
    session.plan_ready(plan_task(request, session.planner_config))


def start(session: NotebookSession, scenario: dict, task_id: int) -> tuple[Console, Rig]:
    """Load a task, give the session its first telemetry and START it at t = 0."""
    console = Console()
    load(session, console, scenario, task_id)
    rig = Rig(scenario['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(task_id)), 0.0)
    return console, rig


def run_loop(session: NotebookSession, rig: Rig, start_s: float, max_ticks: int,
             until: tuple[TaskState, ...] = (TaskState.SUCCEEDED, TaskState.FAILED,
                                               TaskState.STOPPED)) -> tuple[float, list]:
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
    code = ('import sys, hrm_planner.notebook_session; '
            'assert "rclpy" not in sys.modules, "rclpy imported"')
    subprocess.run([sys.executable, '-c', code], check=True)


@pytest.mark.parametrize('field, value', [('control_period_s', 0.0),
                                          ('telemetry_timeout_s', 0.01),
                                          ('status_period_s', math.nan),
                                          ('command_lead_s', 2.0)])
def test_config_rejects_bad_values(field, value):
    """A bad setting raises SessionError naming the field."""
    with pytest.raises(SessionError) as caught:
        SessionConfig(**{field: value})
    assert caught.value.field == field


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
        Console().send(split_task_text(3, yaml.safe_dump(bad))[0]), 0.0)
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


def test_failed_joints_lock_then_stop_when_infeasible(session):
    """TRACKING_ERROR on joint 4 locks it (commanded at its failure angle); a second failure
    leaves one joint for a 2-D task: STOPPED with a reason naming the joint."""
    _, rig = start(session, SHORT, 13)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    rig.faults[3] = JointFault.TRACKING_ERROR
    angle_4 = rig.q_rad[3]
    now_s, commands = run_loop(session, rig, now_s, 3)
    assert session.counters.failed_joints == [4] and 4 in session.planner.failed_joints
    assert commands[-1].positions_rad[3] == angle_4 and commands[-1].velocities_rad_s[3] == 0
    rig.faults[4] = JointFault.ENCODER
    run_loop(session, rig, now_s, 3)
    assert session.state is TaskState.STOPPED and 'joint 5 failed' in session.fault


def test_pause_holds_and_resume_continues(session):
    """PAUSE: hold commands at the paused position, task clock frozen; RESUME tracks again."""
    console, rig = start(session, SHORT, 14)
    now_s, _ = run_loop(session, rig, 0.0, 10)
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Pause(14)), now_s)),
                      Ack)
    paused_q, task_time = rig.q_rad.copy(), session.task_time_s
    now_s, commands = run_loop(session, rig, now_s, 10)
    assert all(c.velocities_rad_s == (0.0,) * 7 for c in commands)
    np.testing.assert_allclose(rig.q_rad, paused_q)
    assert session.task_time_s == task_time and session.state is TaskState.PAUSED
    assert isinstance(reply_of(session.on_operator_datagram(console.send(Resume(14)), now_s)),
                      Ack)
    run_loop(session, rig, now_s, 2000)
    assert session.state is TaskState.SUCCEEDED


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
    console = Console()
    load(session, console, WITH_OBSTACLE, 16)
    rig = Rig(SHORT['q_initial_deg'])
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(16)), 0.0)
    now_s, _ = run_loop(session, rig, 0.0, 4)
    update = ObstacleUpdate(16, 0, (2.0, 2.0, 2.0), (0.0, 0.0, 0.0))
    assert isinstance(reply_of(session.on_operator_datagram(console.send(update), now_s)), Ack)
    np.testing.assert_allclose(session.planner.obstacles[0].position_at(session.task_time_s),
                               (2.0, 2.0, 2.0))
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
    np.testing.assert_allclose(session.telemetry.positions_rad,
                               np.radians(SHORT['q_initial_deg']))


def test_duplicate_telemetry_does_not_make_the_measurement_look_fresh(session):
    """The same telemetry datagram again later is counted and ignored: its age keeps growing."""
    rig = Rig(SHORT['q_initial_deg'])
    data = rig.telemetry(1.0)
    session.on_telemetry_datagram(data, 1.0)
    session.on_telemetry_datagram(data, 1.2)
    assert session.counters.duplicate_telemetry == 1
    assert session.telemetry_age_s(1.2) == pytest.approx(0.2)


@pytest.mark.parametrize('faults', [LinkFaultConfig(duplicate_fraction=0.2, seed=1),
                                    LinkFaultConfig(reorder_fraction=0.2, seed=2),
                                    LinkFaultConfig(corrupt_fraction=0.2, seed=3),
                                    LinkFaultConfig(loss_fraction=0.2, seed=4)],
                         ids=['duplicate', 'reorder', 'corrupt', 'loss'])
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
    assert counters.link_errors['telemetry:CrcError'] == counters.bad_telemetry == (
        counts.corrupted)


def test_scenario_fixture_parses():
    """The inline scenarios are valid scenario-format data."""
    for data in (PAPER_FREE, SHORT, WITH_OBSTACLE):
        assert parse_scenario(data).name == data['name']


def test_waits_for_the_rig_to_run(session):
    """After START the session holds until the rig reports RUN (a start-up FAULT is cleared by
    the RUN that the command stream brings), then steps; a FAULT after that fails the task."""
    console = Console()
    load(session, console, SHORT, 17)
    rig = Rig(SHORT['q_initial_deg'])
    rig.rig_state = RigState.FAULT
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(17)), 0.0)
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
    console = Console()
    load(session, console, SHORT, 18)
    rig = Rig(SHORT['q_initial_deg'])
    rig.rig_state = RigState.WATCHDOG_HOLD
    session.on_telemetry_datagram(rig.telemetry(0.0), 0.0)
    session.on_operator_datagram(console.send(Start(18)), 0.0)
    run_loop(session, rig, 0.0, 100)
    assert session.state is TaskState.FAILED and 'WATCHDOG_HOLD' in session.fault
    assert session.counters.steps == 0
