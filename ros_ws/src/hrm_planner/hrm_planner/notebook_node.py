"""Notebook planner node (`ros2 run hrm_planner notebook_planner`, node /notebook_planner).

The simulation notebook of the rig: operator commands arrive over the UDP link from the console,
measured joint states over the UDP link from the ground inspection; the task session
(`notebook_session`) runs the planner core online in closed loop and the node sends its joint
commands back over UDP. A thin adapter: parameters -> SessionConfig -> NotebookSession; the
reference is chosen in a worker process (seconds of CPU, kept off the executor's GIL) while the
session reports LOADING. In lockstep (use_sim_time) the notebook is busy while the worker runs:
simulated time waits for the plan, so the plan is ready at the same instant in every run.

Publishes /robot_description (latched; the default arm at start-up, the task's arm on load), the
planned tool path and joint trajectory (latched), /min_distance (the TRUE minimum clearance over
all segment-obstacle pairs, from runner.PlanningChecker: a few exact distances per step for the
shipped scenarios; inf without obstacles; the pre-selected index H_dmin the controller used is on
/diagnostics), markers of the arm capsules, obstacles and closest points, and /diagnostics
(with the faults injected on the two incoming UDP links by the `link_fault_*` parameters,
hrm_msgs_py.link_faults_node). The operator deadman (notebook_session): `operator_timeout_s`
[s, sim time; 0 disables] after the last accepted operator datagram, a task whose console sent
heartbeats is paused and held; /diagnostics counts `heartbeats` and `deadman_pauses` and shows
`deadman_armed`.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from std_msgs.msg import Float64, String, UInt8MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg, topic_qos
from hrm_msgs_py.diagnostics import (
    OK,
    TASK_SESSION_STATUS,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.errors import KeyFileError
from hrm_msgs_py.link_faults_node import LinkFaultParameters
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_parameters import LINK_FAULT_PARAMETERS
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    MIN_DISTANCE_TOPIC,
    PLANNER_MARKERS_TOPIC,
    PLANNER_TASK_TOPIC,
    PLANNER_TOOL_PATH_TOPIC,
    PLANNER_TRAJECTORY_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
    VISION_TARGET_TOPIC,
)
from hrm_msgs_py.udp_link import DEFAULT_KEY_FILE, load_key, session_sender_id
from hrm_planner.conversions import (
    arm_markers,
    closest_point_markers,
    marker_array,
    min_distance_msg,
    obstacle_markers,
    robot_description_msg,
    tool_path_msg,
    trajectory_msg,
)
from hrm_planner.errors import ScenarioError
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.notebook_session import NotebookSession, SessionConfig
from hrm_planner.parameters import INCOMING_LINKS, NOTEBOOK_PLANNER
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.robot import N_JOINTS, RobotSpec, default_robot_spec
from hrm_planner.scenario import (
    DEFAULT_JOINT_LIMIT_DEG,
    DEFAULT_MAX_JOINT_SPEED_DEG_S,
    Scenario,
)
from hrm_planner.task_planning import (
    LoadRequest,
    PlanResult,
    RestPlan,
    plan_rest,
    plan_task,
    worker_ready,
)
from hrm_planner.task_view import TaskView, target_estimate_from_json
from hrm_planner.urdf import robot_to_urdf


def default_key_file() -> str:
    """$HRM_KEY_FILE, else the set-up's default path."""
    return os.environ.get('HRM_KEY_FILE') or os.path.expanduser(DEFAULT_KEY_FILE)


@dataclass(frozen=True)
class NotebookConfig:
    """Validated parameters of the notebook node."""

    key_file: str
    session: SessionConfig
    marker_period_s: float
    diagnostics_period_s: float
    trajectory_samples: int
    command_speed_fraction: float
    target_source: str
    camera_frame_period_s: float
    vision_timeout_s: float


PLANNER_NICENESS = 10  # added to the planning worker's nice value (lower CPU priority)


class NotebookPlannerNode(RigNode):
    """The simulation notebook: UDP peer of the console and of the ground inspection."""

    def __init__(self, node_name: str = 'notebook_planner', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        self.node_time = NodeTime(self, thread_calls=True)
        self.config = self._read_config()
        self.link_faults = LinkFaultParameters(self, INCOMING_LINKS)
        key = load_key(self.config.key_file)
        self.session = NotebookSession(
            key,
            self.config.session,
            PlannerConfig(
                control_period_s=self.config.session.control_period_s,
                command_speed_fraction=self.config.command_speed_fraction,
            ),
        )
        # Planning runs in a worker process: seconds of CPU that would otherwise fight the
        # executor thread for the GIL (and it can use another core). At a lower CPU priority:
        # planning has no deadline, the rig's bus frames do.
        self._pool = ProcessPoolExecutor(
            max_workers=1,
            mp_context=multiprocessing.get_context('spawn'),
            initializer=os.nice,
            initargs=(PLANNER_NICENESS,),
        )
        # Start the worker now: a spawned interpreter takes most of a second to import the
        # planner, which would otherwise delay the first task's answer.
        self._pool.submit(worker_ready)
        clock = self.node_time
        self._plans_in_flight = 0
        self._tick_waits_for_rest = False  # lockstep: a tick deferred until the rest is planned
        clock.on_admitted(
            lambda after_ns: self.session.set_sender_id(
                session_sender_id(self.get_name(), after_ns)
            )
        )
        self._to_inspection = clock.publisher(UInt8MultiArray, UDP_NOTEBOOK_TO_INSPECTION)
        self._to_console = clock.publisher(UInt8MultiArray, UDP_NOTEBOOK_TO_CONSOLE)
        self._description_pub = self.create_publisher(
            String, ROBOT_DESCRIPTION_TOPIC, topic_qos(ROBOT_DESCRIPTION_TOPIC)
        )
        self._path_pub = self.create_publisher(
            PathMsg, PLANNER_TOOL_PATH_TOPIC, topic_qos(PLANNER_TOOL_PATH_TOPIC)
        )
        self._trajectory_pub = self.create_publisher(
            JointTrajectory, PLANNER_TRAJECTORY_TOPIC, topic_qos(PLANNER_TRAJECTORY_TOPIC)
        )
        self._distance_pub = self.create_publisher(
            Float64, MIN_DISTANCE_TOPIC, topic_qos(MIN_DISTANCE_TOPIC)
        )
        self._marker_pub = self.create_publisher(
            MarkerArray, PLANNER_MARKERS_TOPIC, topic_qos(PLANNER_MARKERS_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self._task_pub = self.create_publisher(
            String, PLANNER_TASK_TOPIC, topic_qos(PLANNER_TASK_TOPIC)
        )
        self._task_shown: tuple[int, int, float | None] | None = None
        self._loaded_s = 0.0
        self._loaded_scenario: Scenario | None = None  # as uploaded: the world the VR shows
        # target_source 'vision': the task waiting for its estimate, from which frame on, and
        # the wall deadline of that wait
        self._vision_wait: tuple[LoadRequest, float, float] | None = None
        if self.config.target_source == 'vision':
            self.create_subscription(
                String, VISION_TARGET_TOPIC, self._on_estimate, topic_qos(VISION_TARGET_TOPIC)
            )
            self.create_timer(0.2, self._check_vision_timeout)
        clock.subscription(
            UInt8MultiArray,
            UDP_CONSOLE_TO_NOTEBOOK,
            self.link_faults.wrap(UDP_CONSOLE_TO_NOTEBOOK, self._on_operator),
        )
        clock.subscription(
            UInt8MultiArray,
            UDP_INSPECTION_TO_NOTEBOOK,
            self.link_faults.wrap(UDP_INSPECTION_TO_NOTEBOOK, self._on_telemetry),
        )
        clock.every(self.config.session.control_period_s, self._on_control)
        clock.every(self.config.marker_period_s, self._on_markers)
        clock.every(self.config.diagnostics_period_s, self._on_diagnostics)
        self._robot = default_robot_spec()
        self._kinematics = ArmKinematics(self._robot)
        self._publish_description(
            self._robot,
            np.radians([DEFAULT_JOINT_LIMIT_DEG] * N_JOINTS),
            math.radians(DEFAULT_MAX_JOINT_SPEED_DEG_S),
        )
        self._last_h_dmin_m = math.inf
        self._step_wall_s: list[float] = []
        self._ticks = 0
        self.get_logger().info(
            f'notebook ready: control period {self.config.session.control_period_s:g} s, '
            f'operator key {self.config.key_file}'
        )

    def _read_config(self) -> NotebookConfig:
        values = declare(self, NOTEBOOK_PLANNER.without(LINK_FAULT_PARAMETERS))
        session = SessionConfig(
            control_period_s=values['control_period_s'],
            telemetry_timeout_s=values['telemetry_timeout_s'],
            status_period_s=values['status_period_s'],
            start_tolerance_rad=math.radians(values['start_tolerance_deg']),
            command_lead_s=values['command_lead_s'],
            rig_run_timeout_s=values['rig_run_timeout_s'],
            operator_timeout_s=values['operator_timeout_s'],
        )
        return NotebookConfig(
            values['key_file'] or default_key_file(),
            session,
            values['marker_period_s'],
            values['diagnostics_period_s'],
            values['trajectory_samples'],
            values['command_speed_fraction'],
            target_source=values['target_source'],
            camera_frame_period_s=values['camera_frame_period_s'],
            vision_timeout_s=values['vision_timeout_s'],
        )

    def _now_s(self) -> float:
        return self.node_time.now_s()

    def _stamp(self) -> object:
        return self.node_time.now().to_msg()

    def _log(self, lines: tuple[str, ...], warn: bool = False) -> None:
        logger = self.get_logger()
        for line in lines:
            if warn:
                logger.warning(line)
            else:
                logger.info(line)

    def _send_console(self, datagrams: tuple[bytes, ...]) -> None:
        for datagram in datagrams:
            self._to_console.publish(datagram_to_msg(datagram))

    def _send_inspection(self, datagrams: tuple[bytes, ...]) -> None:
        for datagram in datagrams:
            self._to_inspection.publish(datagram_to_msg(datagram))

    def _on_operator(self, msg: UInt8MultiArray) -> None:
        outcome = self.session.on_operator_datagram(datagram_from_msg(msg), self._now_s())
        self._log(outcome.log, warn=not outcome.accepted)
        self._send_inspection(outcome.to_inspection)
        self._send_console(outcome.replies)
        if outcome.load is not None:
            self._loaded_s = self._now_s()
            self._loaded_scenario = outcome.load.scenario
            if self.config.target_source == 'vision':
                self._wait_for_vision(outcome.load)
            else:
                self._start_planning(outcome.load)
        self._show_task()

    def _wait_for_vision(self, request: LoadRequest) -> None:
        """The machine-vision baseline: plan once the vision node has estimated the target
        from the first camera frame after the upload. Simulated time runs on to that frame's
        instant (the camera films it from the arm's state then), then waits for the estimate,
        so the answer comes at the same instant in every run."""
        period = self.config.camera_frame_period_s
        frame_s = (math.floor(self._loaded_s / period + 1e-9) + 1) * period
        deadline = time.monotonic() + self.config.vision_timeout_s
        self._vision_wait = (request, frame_s, deadline)
        self.get_logger().info(
            f'task {request.task_id}: waiting for the vision estimate from '
            f'the camera frame at {frame_s:.3f} s'
        )
        self.node_time.at(frame_s, lambda: self._hold_for_estimate(request.task_id))

    def _hold_for_estimate(self, task_id: int) -> None:
        if self._vision_wait is not None and self._vision_wait[0].task_id == task_id:
            self.node_time.set_busy(True)

    def _on_estimate(self, msg: String) -> None:
        try:
            estimate = target_estimate_from_json(msg.data)
        except ScenarioError as error:
            self.get_logger().warning(f'bad target estimate: {error}')
            return
        wait = self._vision_wait
        if (
            wait is None
            or estimate.task_id != wait[0].task_id
            or (estimate.frame_stamp_s < wait[1] - 1e-9)
        ):
            return  # another task's, or from a frame before the one awaited
        self._vision_wait = None
        request = wait[0]
        if estimate.q_target_rad is None:
            self._log(
                self.session.refuse_load(request.task_id, f'refused: vision: {estimate.reason}'),
                warn=True,
            )
            self.node_time.set_busy(self._plans_in_flight > 0)
            return
        retargeted = self.session.retarget(request.task_id, np.array(estimate.q_target_rad))
        self.get_logger().info(
            f'task {request.task_id}: vision estimate from the frame at '
            f'{estimate.frame_stamp_s:.3f} s ({estimate.compute_wall_s * 1e3:.1f} ms): target '
            f'{np.round(np.degrees(estimate.q_target_rad), 3).tolist()} deg'
        )
        if retargeted is None:
            self.node_time.set_busy(self._plans_in_flight > 0)
            return
        self._start_planning(retargeted)

    def _check_vision_timeout(self) -> None:
        wait = self._vision_wait
        if wait is not None and time.monotonic() > wait[2]:
            self._vision_wait = None
            self._log(
                self.session.refuse_load(
                    wait[0].task_id,
                    f'refused: vision: no target estimate within '
                    f'{self.config.vision_timeout_s:g} s (is the vision node running?)',
                ),
                warn=True,
            )
            self.node_time.set_busy(self._plans_in_flight > 0)

    def _show_task(self) -> None:
        """Publish the loaded task when it, or its START, is new (latched, for the VR). It is
        the scenario as uploaded, whose target state places the module in the world, even when
        the vision baseline plans to its own estimate of that state."""
        session = self.session
        scenario = self._loaded_scenario
        if session.scenario is None or scenario is None:
            return
        start_s = session.scenario_zero_s(self._now_s())
        if start_s is not None:
            start_s = round(start_s, 9)  # changes only while the task clock stands (pauses)
        shown = (session.task_id, id(scenario), start_s)
        if shown == self._task_shown:
            return
        self._task_shown = shown
        self._task_pub.publish(
            String(data=TaskView(session.task_id, scenario, self._loaded_s, start_s).to_json())
        )

    def _start_planning(self, request: LoadRequest) -> None:
        scenario = request.scenario
        self._robot = scenario.robot
        self._kinematics = ArmKinematics(scenario.robot)
        self._publish_description(
            scenario.robot, scenario.joint_limits_rad, scenario.max_joint_speed_rad_s
        )
        self.get_logger().info(f'task {request.task_id} ({scenario.name!r}) loaded: planning')
        self._plans_in_flight += 1
        self.node_time.set_busy(True)
        future = self._pool.submit(plan_task, request, self.session.planner_config)
        future.add_done_callback(
            lambda done: self.node_time.call_soon_threadsafe(
                lambda: self._take_plan(self._plan_result(request, done))
            )
        )

    def _take_plan(self, result: PlanResult) -> None:
        """The worker's plan, on the executor thread: READY (or FAILED), then time goes on."""
        self._log(self.session.plan_ready(result))
        if self.session.telemetry is not None:  # else START would be refused: the next tick
            self._send_console(self.session.due_status(self._now_s()))
        if self.session.plan is result and result.reference is not None:
            stamp = self._stamp()
            self._path_pub.publish(tool_path_msg(result.reference.tool_path.points_m, stamp))
            self._trajectory_pub.publish(
                trajectory_msg(result.reference, stamp, self.config.trajectory_samples)
            )
        if self.session.plan is result and result.prefix is not None:
            # The rest is planned while the arm runs the prefix; the session needs it at
            # commit_s (_on_control holds simulated time there until it has come).
            future = self._pool.submit(plan_rest, result, self.session.planner_config)
            future.add_done_callback(
                lambda done: self.node_time.call_soon_threadsafe(
                    lambda: self._take_rest(self._rest_result(result, done))
                )
            )
        self._plans_in_flight -= 1
        self.node_time.set_busy(self._plans_in_flight > 0)  # a task loaded again meanwhile

    def _take_rest(self, rest: RestPlan) -> None:
        """The worker's plan of the rest, on the executor thread; a tick deferred for it runs
        now, at the instant it was due, then time goes on."""
        self._log(self.session.rest_ready(rest))
        if self.session.rest is rest and rest.reference is not None:
            stamp = self._stamp()  # the latched views show the rest (its clock from commit_s)
            self._path_pub.publish(tool_path_msg(rest.reference.tool_path.points_m, stamp))
            self._trajectory_pub.publish(
                trajectory_msg(rest.reference, stamp, self.config.trajectory_samples)
            )
        if self._tick_waits_for_rest:
            self._tick_waits_for_rest = False
            self._on_control()
            self.node_time.set_busy(self._plans_in_flight > 0)

    @staticmethod
    def _rest_result(plan: PlanResult, done: Future) -> RestPlan:
        """The worker's plan of the rest, or a refusal naming why the worker failed."""
        try:
            return done.result()
        except Exception as error:  # a crashed or broken worker: the task cannot go on
            assert plan.prefix is not None
            return RestPlan(
                plan.task_id,
                plan.scenario,
                plan.prefix.commit_s,
                None,
                f'refused: the planning worker failed: {error!r}',
                (),
                0.0,
            )

    @staticmethod
    def _plan_result(request: LoadRequest, done: Future) -> PlanResult:
        """The worker's result, or a refusal naming why the worker failed."""
        try:
            return done.result()
        except Exception as error:  # a crashed or broken worker refuses the task
            return PlanResult(
                request.task_id,
                request.scenario,
                None,
                f'refused: the planning worker failed: {error!r}',
                (),
                0.0,
            )

    def destroy_node(self) -> None:
        """Stop the planning worker too."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()

    def _publish_description(
        self, robot: RobotSpec, limits_rad: np.ndarray, speed_rad_s: float
    ) -> None:
        self._description_pub.publish(
            robot_description_msg(robot_to_urdf(robot, np.asarray(limits_rad), speed_rad_s))
        )

    def _on_telemetry(self, msg: UInt8MultiArray) -> None:
        self._log(
            self.session.on_telemetry_datagram(datagram_from_msg(msg), self._now_s()), warn=True
        )

    def _on_control(self) -> None:
        if self.node_time.lockstep and self.session.rest_due():
            # Deterministic: the step at commit_s always tracks the rest, however long the
            # worker takes; simulated time waits (the notebook is busy) until it is planned.
            self._tick_waits_for_rest = True
            self.node_time.set_busy(True)
            return
        now_s = self._now_s()
        started = time.perf_counter()
        output = self.session.tick(now_s)
        self._ticks += 1
        self._send_inspection(output.to_inspection)
        self._send_console(output.to_console)
        self._log(output.log, warn=self.session.state in (TaskState.FAILED, TaskState.STOPPED))
        self._show_task()
        if output.step is not None:
            self._last_h_dmin_m = output.step.h_dmin_m
            self._distance_pub.publish(min_distance_msg(output.min_clearance_m))
            self._step_wall_s.append(time.perf_counter() - started)

    def _on_markers(self) -> None:
        telemetry = self.session.telemetry
        if telemetry is None:
            return
        stamp = self._stamp()
        planner = self.session.planner
        if planner is not None:
            kinematics, obstacles = planner.kinematics, planner.obstacles
            t_s = self.session.planner_time_s
        else:
            kinematics, obstacles, t_s = self._kinematics, [], 0.0
            kinematics.update(np.array(telemetry.positions_rad))
        report = (
            self.session.last_step.report
            if (self.session.last_step is not None and planner is not None)
            else None
        )
        markers = [
            *arm_markers(kinematics, self._robot.segment_radius_m, stamp),
            *obstacle_markers(obstacles, t_s, stamp),
            *closest_point_markers(report, stamp),
        ]
        self._marker_pub.publish(marker_array(markers))

    def _on_diagnostics(self) -> None:
        session, now_s = self.session, self._now_s()
        counters = session.counters
        age = session.telemetry_age_s(now_s)
        injected = self.link_faults.active
        trouble = (
            session.fault
            or injected
            or (age > session.config.telemetry_timeout_s and session.state is TaskState.RUNNING)
        )
        level = WARN if trouble else OK
        steps = sorted(self._step_wall_s)
        self._step_wall_s.clear()
        values: dict[str, object] = {
            'state': session.state.name,
            'task_id': session.task_id,
            'fault': session.fault,
            'progress': f'{session.progress:.4f}',
            'end_error_m': f'{session.end_error_m:.6f}',
            'min_clearance_m': f'{session.min_clearance_m:.6f}',
            'h_dmin_m': f'{self._last_h_dmin_m:.6f}',
            'telemetry_age_s': f'{age:.4f}',
            'control_ticks': self._ticks,
            'step_wall_p50_s': f'{steps[len(steps) // 2]:.6f}' if steps else 'n/a',
            'step_wall_max_s': f'{steps[-1]:.6f}' if steps else 'n/a',
            **{
                name: getattr(counters, name)
                for name in (
                    'operator_datagrams',
                    'acks',
                    'naks',
                    'bad_datagrams',
                    'tag_failures',
                    'replays',
                    'telemetry_datagrams',
                    'bad_telemetry',
                    'duplicate_telemetry',
                    'out_of_order_telemetry',
                    'stale_ticks',
                    'steps',
                    'commands_sent',
                    'status_sent',
                    'heartbeats',
                    'deadman_pauses',
                )
            },
            'deadman_armed': session.deadman_armed,
            **{f'bad:{key}': count for key, count in sorted(counters.link_errors.items())},
            'failed_joints': counters.failed_joints,
            **self.link_faults.diagnostics(),
        }
        message = (session.fault or session.state.name.lower()) + (
            ' (link faults injected)' if injected else ''
        )
        self._diagnostics_pub.publish(
            diagnostic_array(
                self._stamp(),
                [
                    diagnostic_status(
                        status_name(self.get_name(), TASK_SESSION_STATUS),
                        'notebook',
                        level,
                        message,
                        values,
                    )
                ],
            )
        )


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_planner notebook_planner`."""
    return run_node(
        'notebook_planner',
        NotebookPlannerNode,
        args,
        {
            KeyFileError: (
                'operator key',
                '(make setup creates it; or set the key_file parameter / HRM_KEY_FILE)',
            ),
        },
    )


if __name__ == '__main__':
    sys.exit(main())
