"""The online escape-velocity planner: one control step from the measured configuration.

The step is the control law (the paper's Eq. 8 via `escape_ik`): the tool tracks the reference
in the task subspace, the joints follow its posture path in the null space, critical points
escape the obstacles, and the command stays within the joint limits and the speed limit. What is
not the control law lives beside it: the reference and its candidates in `reference`, pre-motion
refusals in `admission`, when a run stops in `progress`, the task subspace in `task_space`.

The same object runs offline in `runner` (simulated joints) and online in the notebook node (joint
states measured over the links): it keeps only the reference clock and the set of working joints,
so every step is closed-loop on the configuration it is given.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from hrm_planner.distance_index import DistanceReport, PreselectedDistanceIndex
from hrm_planner.errors import PlannerError
from hrm_planner.escape_ik import (
    CriticalPoints,
    EscapeGains,
    escape_velocity_ik,
    limit_closing,
    project_safe,
    scale_to_speed_limit,
)
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.progress import PlanStatus, ProgressMonitor, Stop
from hrm_planner.reference import Reference, candidate_references
from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario
from hrm_planner.task_space import (
    Reachability,
    generic_rank,
    norm,
    task_basis,
    tool_reachability,
)

GOAL_THRESHOLD_FRACTION = 0.8
"""At the end of the reference, escape is active below this fraction of the target
configuration's clearance when that is under the threshold (see `_goal_gains`)."""


@dataclass(frozen=True)
class StepOutput:
    """One control step's command and what it saw."""

    qdot_rad_s: np.ndarray  # (7,) zero on locked and failed joints
    status: PlanStatus
    reason: str
    h_dmin_m: float  # the pre-selected minimum distance index; inf when the arm is safe
    tool_error_m: float  # distance of the tool to the current reference point
    goal_error_m: float  # distance of the tool to the target tool point
    progress: float  # sigma of the time law, 0..1
    speed_scale: float  # uniform scale applied for the speed limit (1 = none)
    report: DistanceReport


class EscapeVelocityPlanner:
    """Tracks a reference with Eq. 8, escaping obstacles in the null space.

    Without an explicit reference it tracks the first candidate; `runner.choose_reference`
    simulates every candidate in closed loop and picks the best one.
    """

    def __init__(
        self,
        scenario: Scenario,
        config: PlannerConfig | None = None,
        reference: Reference | None = None,
    ) -> None:
        self.scenario = scenario
        self.config = config or PlannerConfig()
        self.kinematics = ArmKinematics(scenario.robot)
        self.obstacles = [Obstacle(spec) for spec in scenario.obstacles]
        self.index = PreselectedDistanceIndex(
            scenario.robot.segment_radius_m, self.obstacles, scenario.safety_threshold_m
        )
        self.gains = EscapeGains(
            threshold_m=scenario.safety_threshold_m,
            escape_speed_m_s=self.config.escape_speed_m_s,
            stop_distance_m=self.config.stop_distance_m,
            damper_gain_1_s=self.config.damper_gain_1_s,
            singular_floor=self.config.singular_floor,
            damping_max=self.config.damping_max,
        )
        self.active = scenario.moving_mask
        self.failed_joints: list[int] = []
        self.q_start_rad = np.array(scenario.q_initial_rad, dtype=float)
        self.q_goal_rad = np.array(scenario.q_target_rad, dtype=float)
        self.goal_tool_m = self.kinematics.tool_position_at(self.q_goal_rad)
        self.task_dimension = generic_rank(
            self.kinematics, self.active, self.q_start_rad, scenario.joint_limits_rad
        )
        self._update_active_limits()
        self.reference = reference or next(candidate_references(scenario, self.config))
        self.monitor = ProgressMonitor(scenario, self.config)
        self.kinematics.update(self.q_goal_rad)
        self._goal_endpoints_m = tuple(p.copy() for p in self.kinematics.segment_endpoints_m())
        self.kinematics.update(self.q_start_rad)  # fail_joint may read it before a step
        self._static_goal_gains = self._fixed_goal_gains(0.0)
        self._tau_s = 0.0
        self._rate = 1.0

    def update_obstacle(
        self, index: int, position_m: np.ndarray, velocity_m_s: np.ndarray, t_s: float
    ) -> None:
        """An operator's obstacle update: obstacle `index` is at `position_m` at time t_s and
        moves at `velocity_m_s` from then on (the reference is kept; the escape term reacts)."""
        if not 0 <= index < len(self.obstacles):
            raise PlannerError(f'obstacle index {index} out of range 0..{len(self.obstacles) - 1}')
        position = np.asarray(position_m, dtype=float)
        velocity = np.asarray(velocity_m_s, dtype=float)
        if (
            position.shape != (3,)
            or velocity.shape != (3,)
            or not (np.isfinite(position).all() and np.isfinite(velocity).all())
        ):
            raise PlannerError('obstacle position and velocity need 3 finite values each')
        spec = dataclasses.replace(
            self.obstacles[index].spec,
            position_m=tuple(position - velocity * t_s),
            velocity_m_s=tuple(velocity),
        )
        self.obstacles[index] = Obstacle(spec)
        self.index = PreselectedDistanceIndex(
            self.scenario.robot.segment_radius_m, self.obstacles, self.scenario.safety_threshold_m
        )
        self._static_goal_gains = self._fixed_goal_gains(t_s)

    def fail_joint(self, joint: int) -> None:
        """Lock a failed joint (1-based) where it is; the remaining joints carry on."""
        if joint in self.failed_joints or not self.active[joint - 1]:
            return
        self.failed_joints.append(joint)
        self.active[joint - 1] = False
        self.task_dimension = generic_rank(
            self.kinematics, self.active, self.kinematics.q_rad, self.scenario.joint_limits_rad
        )
        self._update_active_limits()

    def target_reachability(self, q_rad: np.ndarray) -> Reachability:
        """Whether the target tool point is within `goal_tolerance_m` of the working joints'
        reach, the other joints where `q_rad` has them (a failed joint where it failed). Seeded
        with the target configuration of the working joints (`tool_reachability`)."""
        q = np.asarray(q_rad, dtype=float)
        target_q = np.where(self.active, self.q_goal_rad, q)
        return tool_reachability(
            self.kinematics,
            self.active,
            q,
            self.scenario.joint_limits_rad,
            self.goal_tool_m,
            self.scenario.goal_tolerance_m,
            (target_q,),
        )

    def _update_active_limits(self) -> None:
        """Per-step constants of the working joints: their limits, and whether all 7 work."""
        self._all_active = bool(self.active.all())
        limits = self.scenario.joint_limits_rad[self.active]
        self._lower_rad, self._upper_rad = limits[:, 0].copy(), limits[:, 1].copy()

    def step(self, t_s: float, q_rad: np.ndarray) -> StepOutput:
        """The joint velocity command for the measured configuration q (7,) at time t.

        This runs every control period: scalars stay Python floats and the working-joint
        selection is skipped when every joint works (see bench/bench_step_cost.py).
        """
        cfg = self.config
        dt = cfg.control_period_s
        q = np.asarray(q_rad, dtype=float)
        k = self.kinematics
        k.update(q)
        p_a, p_b = k.segment_endpoints_m()
        report = self.index.query(p_a, p_b, t_s)
        tool = k.tool_position_m
        goal_error = norm(tool - self.goal_tool_m)

        sigma, dsigma = self.reference.timing.at(self._tau_s)
        x_ref, dx_dsigma, q_ref, dq_dsigma = self.reference.at(sigma)
        tool_error = norm(x_ref - tool)
        stop = self.monitor.stop(
            t_s, q, sigma, report.h_dmin_m, goal_error, self.active, self.failed_joints
        )
        if stop is not None:
            return self._hold(report, stop, tool_error, goal_error)

        # Eq. 8 on the working joints: the task velocity (feed-forward along the reference plus
        # position feedback) in the task subspace, the posture path in the null space, an
        # escape row per critical point.
        J_tool = k.tool_jacobian()  # (3, 7)
        posture_error = q_ref - q
        q_working = q
        if not self._all_active:
            active = self.active
            J_tool, q_working = J_tool[:, active], q[active]
            posture_error, dq_dsigma = posture_error[active], dq_dsigma[active]
        x_dot = dx_dsigma * (dsigma * self._rate) + cfg.position_gain_1_s * (x_ref - tool)
        if self.task_dimension >= 3:
            J_task = J_tool
        else:
            basis = task_basis(J_tool, self.task_dimension)  # (3, r)
            J_task, x_dot = basis.T @ J_tool, basis.T @ x_dot  # (r, n), (r,)
        qdot_posture = dq_dsigma * (dsigma * self._rate) + cfg.posture_gain_1_s * posture_error
        critical = self._critical_points(report) if report.pairs and cfg.avoid_obstacles else None
        gains = self.gains
        if critical is not None and sigma >= 1.0:
            gains = self._static_goal_gains or self._goal_gains(t_s)
        qdot = escape_velocity_ik(J_task, x_dot, qdot_posture, critical, gains)
        # Then the limits: the clearance damper and the joint range left, the speed limit, and
        # no clearance closing past its damper (what the projection could not meet).
        room = cfg.limit_step_fraction / dt
        qdot = project_safe(
            qdot,
            critical,
            gains,
            room * (self._lower_rad - q_working),
            room * (self._upper_rad - q_working),
        )
        speed_limit_rad_s = cfg.command_speed_fraction * self.scenario.max_joint_speed_rad_s
        qdot, scale = scale_to_speed_limit(qdot, speed_limit_rad_s)
        qdot, closing_scale = limit_closing(qdot, critical, gains)
        scale *= closing_scale
        # The reference clock runs only as fast as the arm could follow it, low-pass filtered so
        # that speed scaling and clock rate do not chatter against each other.
        wanted_rate = scale * min(max(1.5 - tool_error / 0.04, 0.1), 1.0)
        self._rate += (wanted_rate - self._rate) * min(1.0, dt / cfg.rate_filter_s)
        self._tau_s += dt * self._rate
        if self._all_active:
            full = qdot
        else:
            full = np.zeros(N_JOINTS)
            full[self.active] = qdot
        return StepOutput(
            full,
            PlanStatus.RUNNING,
            'tracking',
            report.h_dmin_m,
            tool_error,
            goal_error,
            sigma,
            scale,
            report,
        )

    def _fixed_goal_gains(self, t_s: float) -> EscapeGains | None:
        """`_goal_gains` once for all when no obstacle moves (None: per step)."""
        if any(obstacle.is_moving for obstacle in self.obstacles):
            return None
        return self._goal_gains(t_s)

    def _goal_gains(self, t_s: float) -> EscapeGains:
        """The escape gains once the reference has ended at the target configuration: when the
        target itself lies inside the threshold (a goal next to an obstacle), escape starts
        only below GOAL_THRESHOLD_FRACTION of the target's own clearance. With the full
        threshold the escape rows and the posture term settle at an equilibrium short of the
        target (the tool there, joints a degree off), and the run stalls."""
        goal_clearance_m = self.index.query(*self._goal_endpoints_m, t_s).h_dmin_m
        if not goal_clearance_m < self.gains.threshold_m:
            return self.gains
        threshold_m = max(GOAL_THRESHOLD_FRACTION * goal_clearance_m, self.gains.stop_distance_m)
        return dataclasses.replace(self.gains, threshold_m=threshold_m)

    def _critical_points(self, report: DistanceReport) -> CriticalPoints:
        """The closest pairs under the threshold, as escape rows n^T J, for Eq. 8."""
        pairs = report.pairs[: self.config.max_critical_points]
        rows = self.kinematics.normal_rows(
            [pair.segment_index for pair in pairs],
            [pair.point_on_segment_m for pair in pairs],
            [pair.normal for pair in pairs],
        )
        speeds = [0.0] * len(pairs)
        for i, pair in enumerate(pairs):
            obstacle = self.obstacles[pair.obstacle_index]
            if obstacle.is_moving:
                speeds[i] = float(pair.normal @ obstacle.velocity_m_s)
        return CriticalPoints(
            rows if self._all_active else rows[:, self.active],
            tuple(pair.clearance_m for pair in pairs),
            np.array(speeds),
        )

    def _hold(
        self, report: DistanceReport, stop: Stop, tool_error: float, goal_error: float
    ) -> StepOutput:
        return StepOutput(
            np.zeros(N_JOINTS),
            stop.status,
            stop.reason,
            report.h_dmin_m,
            tool_error,
            goal_error,
            stop.progress,
            1.0,
            report,
        )
