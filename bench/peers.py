"""The peer controllers the planner is compared with, and one closed-loop loop to run them all.

Benchmark-only: imports pink, qpsolvers/daqp and roboticstoolbox (requirements-bench.txt), which
the packages never import. Every peer gets the same task as our planner: reach the target tool
position and the target configuration within the speed and joint limits, avoiding the obstacles,
at the same control period, joints integrating the commanded velocity.

- `PinkPeer`: pink (pin-pink) differential IK on our Pinocchio model; a position FrameTask on the
  tool, a PostureTask towards q_target, configuration and velocity limits, and the obstacles as a
  `SelfCollisionBarrier` (control barrier function) over every (link capsule, obstacle) pair of a
  Pinocchio GeometryModel, solved with DAQP.
- `NeoPeer`: NEO (Haviland & Corke, RA-L 2021) as its reference example writes it: QP over
  [qdot; slack] with cost 1/2 Y|qdot|^2 + 1/(2e)|slack|^2 - J_m^T qdot, equality J qdot + slack
  = v (a position servo), rtb's joint-velocity dampers for the limits and one velocity damper per
  (link, obstacle) pair within the influence distance, solved by qpsolvers with DAQP. Kinematics
  (fkine_all, jacob0, jacobm) from roboticstoolbox-python on a DHRobot of RevoluteMDH links; the
  closest points come from coal directly (rtb's `link_collision_damper` needs spatialgeometry
  shapes attached to rtb links; the damper rows are the same formula). A posture term
  w/2 |qdot - k (q_target - q)|^2 lets it meet the joint goal tolerance: a rate k below
  2 / CONTROL_PERIOD_S (as a bare linear cost -(q_target - q) its rate was 1/Y = 100 1/s, and
  the speed box turned it into a limit cycle of +-speed x period about the goal: 0.3-0.4 deg
  at 10 deg/s), a weight w of its own against the slack (a weak posture let the tool servo take
  paper_fig4's planar arm to the other elbow branch), the manipulability term fading out within
  `manipulability_fade_m` of the tool goal (so q_target is the fixed point for any gain: its
  gradient would hold the joints manipulability_gain |J_m| / (w k) rad off), and rtb's joint
  damper stop shrunk below the start's and target's margins to their limits (at 0.05 rad it held
  paper_fig4's q5, whose target is 0.57 deg from its limit, 2.3 deg short).

`PINK_TUNED` and `NEO_TUNED` are the settings bench_peers runs them with, chosen by
bench/tune_peers.py on seeds apart from the evaluation's.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import coal
import numpy as np
import pink
import pinocchio as pin
import qpsolvers
import roboticstoolbox as rtb
from pink.barriers import SelfCollisionBarrier
from pink.exceptions import NoSolutionFound
from pink.tasks import FrameTask, PostureTask
from spatialmath import SE3

from hrm_planner.distance_index import segment_frame
from hrm_planner.kinematics import TOOL_FRAME, ArmKinematics, build_model
from hrm_planner.obstacles import Obstacle
from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario

CONTROL_PERIOD_S = 0.05  # the planner's default control period
REACH_FRACTION = 0.5  # reached below this fraction of the tolerances (as our planner)
STALL_S = 20.0  # no improvement for this long: stop
# The settings bench_peers runs the peers with: the best of `python bench/tune_peers.py`
# (--seeds 20: seeds 5000..5019, apart from the evaluation's; its GRIDS, 12 settings per peer)
# on 2026-12-20: pink 95% success, 0 collisions, 17.3 s median duration (the defaults 85%);
# NEO 100%, 0, 18.5 s (the defaults, stop_m=0.05, with the joint-goal fix: 90%).
PINK_TUNED: dict[str, float] = dict(barrier_gain=1.0, stop_m=0.005, posture_cost=3.0)
NEO_TUNED: dict[str, float] = dict(stop_m=0.005, influence_m=0.15, damper_gain=0.5)


class PeerError(Exception):
    """A peer could not be set up for a scenario."""


@dataclass
class PeerRun:
    """A peer's trajectory, the wall time and process CPU of each of its control steps, and the
    CPU of its set-up (model and solver built from the scenario: its 'planning')."""

    name: str
    reason: str
    t_s: list[float] = field(default_factory=list)
    q_rad: list[list[float]] = field(default_factory=list)
    step_time_s: list[float] = field(default_factory=list)
    step_cpu_s: list[float] = field(default_factory=list)
    setup_cpu_s: float = 0.0


def _active_mask(scenario: Scenario) -> np.ndarray:
    return np.array([j + 1 not in scenario.locked_joints_rad for j in range(N_JOINTS)])


def _segment_capsule(
    p_a_m: np.ndarray, p_b_m: np.ndarray, radius_m: float
) -> tuple[coal.ShapeBase, coal.Transform3s]:
    """A coal capsule (sphere when the segment has no length) and its world pose."""
    rotation, center, half_length = segment_frame(p_a_m, p_b_m)
    shape = coal.Capsule(radius_m, 2.0 * half_length) if half_length > 0 else coal.Sphere(radius_m)
    return shape, coal.Transform3s(rotation, center)


class PinkPeer:
    """pink differential IK with obstacle barriers (see the module docstring)."""

    name = 'pink (CBF, DAQP)'

    def __init__(
        self,
        scenario: Scenario,
        barrier_pairs: int = 8,
        posture_cost: float = 1.0,
        barrier_gain: float = 1.0,
        stop_m: float = 0.005,
    ) -> None:
        self.scenario = scenario
        robot = scenario.robot
        model = build_model(robot)
        model.lowerPositionLimit = scenario.joint_limits_rad[:, 0].copy()
        model.upperPositionLimit = scenario.joint_limits_rad[:, 1].copy()
        model.velocityLimit = np.full(N_JOINTS, scenario.max_joint_speed_rad_s)
        self.active = _active_mask(scenario)
        q0 = np.array(scenario.q_initial_rad, dtype=float)
        for j in np.flatnonzero(~self.active):  # locked: a 2e-9 rad wide configuration limit
            model.lowerPositionLimit[j] = q0[j] - 1e-9
            model.upperPositionLimit[j] = q0[j] + 1e-9
        geometry = pin.GeometryModel()
        segment_ids = []
        for k in range(1, N_JOINTS + 1):  # segment k moves with joint k
            frame_id = model.addJointFrame(k)
            end_m = model.jointPlacements[k + 1].translation if k < N_JOINTS else robot.tool_offset
            shape, pose = _segment_capsule(
                np.zeros(3), np.asarray(end_m, dtype=float), robot.segment_radius_m[k]
            )
            placement = pin.SE3(pose.getRotation(), pose.getTranslation())
            segment_ids.append(
                geometry.addGeometryObject(
                    pin.GeometryObject(f'segment{k}', k, frame_id, placement, shape)
                )
            )
        self.obstacles = [Obstacle(spec) for spec in scenario.obstacles]
        obstacle_ids = [
            geometry.addGeometryObject(
                pin.GeometryObject(
                    f'obstacle{j}', 0, 0, pin.SE3(o.rotation, o.position_at(0.0)), o.geometry
                )
            )
            for j, o in enumerate(self.obstacles)
        ]
        for s in segment_ids:
            for o in obstacle_ids:
                geometry.addCollisionPair(pin.CollisionPair(s, o))
        self.geometry = geometry
        self.obstacle_ids = obstacle_ids
        self.configuration = pink.Configuration(
            model, model.createData(), q0, collision_model=geometry
        )
        goal_m = ArmKinematics(robot).tool_position_at(np.array(scenario.q_target_rad))
        tool_task = FrameTask(TOOL_FRAME, position_cost=1.0, orientation_cost=0.0)
        tool_task.set_target(pin.SE3(np.eye(3), goal_m))
        posture = PostureTask(cost=posture_cost)
        posture.set_target(np.array(scenario.q_target_rad, dtype=float))
        self.tasks = [tool_task, posture]
        pairs = len(segment_ids) * len(obstacle_ids)
        self.barriers = (
            [SelfCollisionBarrier(min(barrier_pairs, pairs), gain=barrier_gain, d_min=stop_m)]
            if pairs
            else []
        )
        self.moving = [o.is_moving for o in self.obstacles]

    def step(self, t_s: float, q_rad: np.ndarray) -> np.ndarray:
        """Joint velocity (7,) for the measured configuration."""
        for j, moving in enumerate(self.moving):
            if moving:
                o = self.obstacles[j]
                self.geometry.geometryObjects[self.obstacle_ids[j]].placement = pin.SE3(
                    o.rotation, o.position_at(t_s)
                )
        self.configuration.update(np.asarray(q_rad, dtype=float))
        try:
            v = pink.solve_ik(
                self.configuration,
                self.tasks,
                CONTROL_PERIOD_S,
                solver='daqp',
                barriers=self.barriers,
                safety_break=False,
            )
        except NoSolutionFound:  # barriers and limits infeasible together: hold, as NEO does
            return np.zeros(N_JOINTS)
        return np.where(self.active, v, 0.0)


class NeoPeer:
    """NEO on a roboticstoolbox DHRobot (see the module docstring)."""

    name = 'NEO (rtb + qpsolvers, DAQP)'

    def __init__(
        self,
        scenario: Scenario,
        influence_m: float = 0.3,
        stop_m: float = 0.05,
        damper_gain: float = 1.0,
        servo_gain_1_s: float = 1.0,
        posture_gain_1_s: float = 10.0,
        posture_weight: float = 1.0,
        joint_weight: float = 0.01,
        manipulability_gain: float = 0.01,
        manipulability_fade_m: float = 0.1,
        limit_influence_rad: float = 0.9,
        limit_stop_rad: float = 0.05,
    ) -> None:
        self.scenario = scenario
        robot = scenario.robot
        limits = scenario.joint_limits_rad
        links = [
            rtb.RevoluteMDH(
                d=row.d_m,
                a=row.a_m,
                alpha=row.alpha_rad,
                offset=row.theta_offset_rad,
                qlim=limits[j],
            )
            for j, row in enumerate(robot.dh_rows)
        ]
        dh_robot = rtb.DHRobot(links, tool=SE3.Trans(*robot.tool_offset), name='hrm_7dof')
        # the same kinematics as an ETS robot: rtb's C-accelerated fkine/jacob0/jacobm path
        self.robot = rtb.Robot(dh_robot.ets())
        self.radii_m = robot.segment_radius_m
        self.obstacles = [Obstacle(spec) for spec in scenario.obstacles]
        self.active = _active_mask(scenario)
        self.goal_m = ArmKinematics(robot).tool_position_at(np.array(scenario.q_target_rad))
        self.q_target = np.array(scenario.q_target_rad, dtype=float)
        self.speed = scenario.max_joint_speed_rad_s
        self.influence_m, self.stop_m, self.damper_gain = influence_m, stop_m, damper_gain
        self.servo_gain, self.posture_gain, self.joint_weight = (
            servo_gain_1_s,
            posture_gain_1_s,
            joint_weight,
        )
        self.posture_weight = posture_weight
        self.manipulability_gain = manipulability_gain
        self.manipulability_fade_m = manipulability_fade_m
        self.limit_influence_rad = limit_influence_rad
        # rtb's joint damper holds every joint limit_stop_rad off its limits: a start or target
        # nearer a limit than that is unreachable (paper_fig4's q5 target is 0.57 deg off its
        # limit), so the stop shrinks to half the smallest such margin
        ends = np.array([scenario.q_initial_rad, scenario.q_target_rad])[:, self.active]
        margin_rad = float(
            np.min(
                np.minimum(ends - limits[self.active, 0], limits[self.active, 1] - ends),
                initial=math.inf,
            )
        )
        self.limit_stop_rad = min(limit_stop_rad, max(0.5 * margin_rad, 0.0))
        self._request = coal.DistanceRequest()
        self._request.enable_signed_distance = True
        self._result = coal.DistanceResult()

    def _damper_rows(self, q: np.ndarray, t_s: float) -> tuple[list[np.ndarray], list[float]]:
        """NEO's link velocity dampers: n^T J_p qdot <= xi (d - ds) / (di - ds) + n^T v_obs."""
        frames = np.array(self.robot.fkine_all(q).A)  # (9, 4, 4): frames 0..7 and the tool
        origins = frames[1:, :3, 3]  # frames 1..7 and the tool point
        axes = frames[1 : N_JOINTS + 1, :3, 2]  # joint i turns about z of frame i
        rows, bounds = [], []
        for k in range(1, N_JOINTS + 1):
            shape, pose = _segment_capsule(origins[k - 1], origins[k], self.radii_m[k])
            for o in self.obstacles:
                result = self._result
                result.clear()
                d = coal.distance(
                    shape, pose, o.geometry, o.transform_at(t_s), self._request, result
                )
                if d >= self.influence_m:
                    continue
                normal = np.array(result.normal)  # link -> obstacle
                point = np.array(result.getNearestPoint1())
                jacobian = np.zeros((3, N_JOINTS))
                for i in range(k):
                    jacobian[:, i] = np.cross(axes[i], point - origins[i])
                rows.append(normal @ jacobian)
                bounds.append(
                    self.damper_gain * (d - self.stop_m) / (self.influence_m - self.stop_m)
                    + float(normal @ o.velocity_m_s)
                )
        return rows, bounds

    def step(self, t_s: float, q_rad: np.ndarray) -> np.ndarray:
        """Joint velocity (7,) for the measured configuration."""
        q = np.asarray(q_rad, dtype=float)
        active = self.active
        n = int(active.sum())
        J = self.robot.jacob0(q)[:3][:, active]  # (3, n)
        Jm = self.robot.jacobm(q, axes='trans').reshape(-1)[active]  # (n,)
        error_m = self.goal_m - self.robot.fkine(q).t
        e = max(float(np.linalg.norm(error_m)), 1e-3)
        Q = np.eye(n + 3)
        Q[:n, :n] *= self.joint_weight + self.posture_weight
        Q[n:, n:] *= 1.0 / e
        # Posture: w/2 |qdot - k (q_target - q)|^2, a joint servo of rate k (stable below
        # 2 / CONTROL_PERIOD_S) whose weight w against the slack is set apart; manipulability
        # fades out at the goal, where it would hold the joints off q_target
        posture = self.posture_weight * self.posture_gain * (self.q_target - q)[active]
        fade = min(1.0, e / self.manipulability_fade_m)
        c = np.concatenate([-self.manipulability_gain * fade * Jm - posture, np.zeros(3)])
        A = np.hstack([J, np.eye(3)])
        b = self.servo_gain * error_m
        Ain_full, bin_full = self.robot.joint_velocity_damper(
            q, self.limit_stop_rad, self.limit_influence_rad, N_JOINTS
        )
        G_rows = [
            np.concatenate([Ain_full[i][active], np.zeros(3)])
            for i in range(N_JOINTS)
            if active[i] and Ain_full[i].any()
        ]
        h_rows = [float(bin_full[i]) for i in range(N_JOINTS) if active[i] and Ain_full[i].any()]
        rows, bounds = self._damper_rows(q, t_s)
        G_rows += [np.concatenate([r[active], np.zeros(3)]) for r in rows]
        h_rows += bounds
        bound = np.concatenate([np.full(n, self.speed), np.full(3, 10.0)])
        solution = qpsolvers.solve_qp(
            Q,
            c,
            np.array(G_rows) if G_rows else None,
            np.array(h_rows) if h_rows else None,
            A,
            b,
            -bound,
            bound,
            solver='daqp',
        )
        out = np.zeros(N_JOINTS)
        if solution is not None:
            out[active] = solution[:n]
        return out


def run_peer(make: Callable[[Scenario], PinkPeer | NeoPeer], scenario: Scenario) -> PeerRun:
    """Closed loop at the control period until reached, stalled or the time limit."""
    started_cpu = time.process_time()
    try:
        peer = make(scenario)
    except Exception as error:  # a peer that cannot model the scenario is a failed run
        raise PeerError(f'{getattr(make, "name", make)}: {error}') from error
    kinematics = ArmKinematics(scenario.robot)
    goal_m = kinematics.tool_position_at(np.array(scenario.q_target_rad))
    active = _active_mask(scenario)
    q = np.array(scenario.q_initial_rad, dtype=float)
    q_goal = np.array(scenario.q_target_rad, dtype=float)
    run = PeerRun(
        peer.name,
        f'time limit {scenario.time_limit_s:g} s reached',
        setup_cpu_s=time.process_time() - started_cpu,
    )
    best, best_t = math.inf, 0.0
    steps = math.floor(scenario.time_limit_s / CONTROL_PERIOD_S + 1e-9)
    for k in range(steps + 1):
        t = k * CONTROL_PERIOD_S
        started, started_cpu = time.perf_counter(), time.process_time()
        qdot = peer.step(t, q)
        run.step_cpu_s.append(time.process_time() - started_cpu)
        run.step_time_s.append(time.perf_counter() - started)
        run.t_s.append(round(t, 9))
        run.q_rad.append(q.tolist())
        error_m = float(np.linalg.norm(kinematics.tool_position_at(q) - goal_m))
        joint_error = float(np.max(np.abs(q - q_goal)[active])) if active.any() else 0.0
        if (
            error_m <= REACH_FRACTION * scenario.goal_tolerance_m
            and joint_error <= REACH_FRACTION * scenario.goal_joint_tolerance_rad
        ):
            run.reason = 'reached'
            break
        score = error_m + joint_error
        if score < best - 1e-4:
            best, best_t = score, t
        elif t - best_t > STALL_S:
            run.reason = f'stalled {error_m:.4f} m from the target'
            break
        if k == steps:
            break
        speed = float(np.max(np.abs(qdot)))
        if speed > scenario.max_joint_speed_rad_s:  # a QP tolerance past the box: clip
            qdot = qdot * (scenario.max_joint_speed_rad_s / speed)
        q = q + qdot * CONTROL_PERIOD_S
    return run
