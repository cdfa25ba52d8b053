"""The online escape-velocity planner: one control step from the measured configuration.

The same object runs offline in `runner` (simulated joints) and online in the notebook node (joint
states measured over the links): it keeps only the reference clock and the set of working joints,
so every step is closed-loop on the configuration it is given.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from hrm_planner.distance_index import DistanceReport, PreselectedDistanceIndex
from hrm_planner.errors import PlannerError
from hrm_planner.escape_ik import (
    CriticalPoints,
    EscapeGains,
    escape_velocity_ik,
    project_safe,
    scale_to_speed_limit,
)
from hrm_planner.joint_space_search import search_joint_path
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.path_timing import (
    JointPath,
    PathTiming,
    smooth_corners,
    sweep_joint_path,
    time_optimal_timing,
)
from hrm_planner.reference import (
    ToolPath,
    node_slopes,
    plan_tool_path,
    polyline_samples,
)
from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario, joints_outside_limits, locked_joint_mismatches


@dataclass(frozen=True)
class PlannerConfig:
    """Controller settings (not part of a scenario)."""

    control_period_s: float = 0.05
    position_gain_1_s: float = 2.0  # tool position feedback
    posture_gain_1_s: float = 1.5  # null-space pull towards the joint posture path
    speed_fraction: float = 0.99  # peak planned joint speed / limit, the rest is for feedback
    # Commands never exceed this fraction of the speed limit: 1 for ideal joints; on the rig the
    # notebook keeps a margin so measured speeds (sampling jitter, servo lag) stay inside it.
    command_speed_fraction: float = 1.0
    ramp_s: float = 1.0  # acceleration ramps of the time law
    max_critical_points: int = 8
    escape_speed_m_s: float = 0.04
    stop_distance_m: float = 0.004
    damper_gain_1_s: float = 0.6
    singular_floor: float = 0.05
    damping_max: float = 0.05
    limit_step_fraction: float = (
        0.5  # a step may use at most this fraction of the joint range left
    )
    reach_fraction: float = 0.5  # reached when errors are below this fraction of the tolerances
    stall_time_s: float = 20.0  # no improvement after the path for this long: stop
    path_stall_s: float = 8.0  # no progress along the path for this long: stop
    rate_filter_s: float = 0.3  # time constant of the reference clock rate
    path_intervals: int = 600  # samples of the tool and joint paths
    # Tool path candidates, from the shortest clear polyline (1.0) to the tool curve of the
    # joint-space line (0.0); runner.choose_reference takes the shortest one that succeeds
    # within max_time_ratio times the lower bound.
    blend_candidates: tuple[float, ...] = (1.0, 0.5)
    plan_clearance_fraction: float = 0.6  # searched paths keep this fraction of the threshold
    moving_time_window_s: float = 2.0  # moving obstacles: checked this long around the
    moving_time_window_fraction: float = 0.15  # planned passing time (+ this fraction of it)
    corner_fraction: float = 0.04  # corners of joint polylines are rounded over this much of sigma
    max_time_ratio: float = 1.10
    # Staged start (runner.plan_prefix): the joint line runs this long, proven collision-free in
    # closed loop for twice as long, while the full selection plans the rest; 0: select first.
    commit_s: float = 1.0
    # False: the plain pseudo-inverse tracker, blind to obstacles (no escape term, no damper, no
    # via candidates, no collision stop): the floor the escape-velocity planner is compared with.
    avoid_obstacles: bool = True


_IDENTITY_3 = np.eye(3)
_IDENTITY_3.setflags(write=False)


def _norm(v: np.ndarray) -> float:
    """Euclidean norm of a short vector (cheaper than np.linalg.norm per control step)."""
    return math.sqrt(float(v @ v))


class PlanStatus(StrEnum):
    """Where a run stands."""

    RUNNING = 'running'
    REACHED = 'reached'
    FAILED = 'failed'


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


def generic_rank(
    kinematics: ArmKinematics,
    active: np.ndarray,
    q_base_rad: np.ndarray,
    limits_rad: np.ndarray,
    seed: int = 7,
) -> int:
    """Rank of the tool position Jacobian over the working joints at generic configurations.

    The task dimension is derived from it (3 for a free 7-DOF arm, 2 on the air-bearing table),
    never assumed. The model's cached state is restored afterwards.
    """
    rng = np.random.default_rng(seed)
    q_saved = kinematics.q_rad.copy()
    rank = 0
    for _ in range(4):
        q = q_base_rad.copy()
        lo, hi = limits_rad[active, 0], limits_rad[active, 1]
        q[active] = rng.uniform(lo, hi)
        kinematics.update(q)
        J = kinematics.tool_jacobian()[:, active]
        s = np.linalg.svd(J, compute_uv=False)
        rank = max(rank, int(np.sum(s > 1e-6 * max(1.0, s[0]))))
    kinematics.update(q_saved)
    return rank


@dataclass(frozen=True)
class Reachability:
    """Whether a tool point is within reach of the working joints: data, not an exception."""

    reachable: bool
    closest_error_m: float  # smallest tool-to-target distance found
    q_closest_rad: np.ndarray  # (7,) the configuration that came closest


def tool_reachability(
    kinematics: ArmKinematics,
    active: np.ndarray,
    q_rad: np.ndarray,
    limits_rad: np.ndarray,
    target_m: np.ndarray,
    tolerance_m: float,
    seeds_rad: tuple[np.ndarray, ...] = (),
    random_starts: int = 8,
    iterations: int = 150,
    seed: int = 11,
) -> Reachability:
    """Damped least-squares IK of the tool position on the working joints, within their limits.

    Started from `q_rad`, from each of `seeds_rad` and from `random_starts` seeded uniform
    configurations of the working joints; the other joints keep their angles in `q_rad`
    (locked or failed). Reachable when the tool comes within `tolerance_m` of `target_m`;
    otherwise `closest_error_m` says how near it got. Obstacles are not considered (a
    necessary condition only). The model's cached state is restored afterwards.
    """
    rng = np.random.default_rng(seed)
    q_base = np.asarray(q_rad, dtype=float)
    lo, hi = limits_rad[active, 0], limits_rad[active, 1]
    starts = [q_base[active], *(np.asarray(q, dtype=float)[active] for q in seeds_rad)]
    starts += [rng.uniform(lo, hi) for _ in range(random_starts)]
    q_saved = kinematics.q_rad.copy()
    best_error, best_q = math.inf, q_base.copy()
    damping_sq = 1e-4  # [m^2]: a few cm of damping near singular configurations
    q = q_base.copy()
    for start in starts:
        q[active] = np.clip(start, lo, hi)
        last_gain_at = 0
        start_best = math.inf
        for iteration in range(iterations):
            kinematics.update(q)
            error_m = target_m - kinematics.tool_position_m  # (3,)
            distance = _norm(error_m)
            if distance < best_error:
                best_error, best_q = distance, q.copy()
            if distance < start_best - 1e-7:
                start_best, last_gain_at = distance, iteration
            if best_error <= 0.1 * tolerance_m or iteration - last_gain_at > 20:
                break
            J = kinematics.tool_jacobian()[:, active]  # (3, n)
            dq = J.T @ np.linalg.solve(J @ J.T + damping_sq * _IDENTITY_3, error_m)
            largest = float(np.abs(dq).max())
            if largest > 0.2:  # [rad] per iteration: stay where the linearization holds
                dq *= 0.2 / largest
            q[active] = np.clip(q[active] + dq, lo, hi)
        if best_error <= 0.1 * tolerance_m:
            break
    kinematics.update(q_saved)
    return Reachability(best_error <= tolerance_m, best_error, best_q)


@dataclass(frozen=True)
class Reference:
    """What the controller tracks: tool path, consistent joint path and their timing."""

    label: str  # how it was made, e.g. 'tool blend 0.5' or 'joint via q3 +30 deg'
    tool_path: ToolPath
    joint_path: JointPath
    timing: PathTiming

    def __post_init__(self) -> None:
        # Both paths and their slopes on one sigma grid, as rows [tool, q, dtool, dq] (M, 20)
        # with their forward differences: a control step samples everything with four numpy ops.
        tool, joints = self.tool_path.points_m, self.joint_path.q_rad
        table = None
        if len(tool) == len(joints):
            values = np.hstack((tool, joints))
            table = np.hstack((values, node_slopes(values)))
            object.__setattr__(self, '_steps', np.diff(table, axis=0))
        object.__setattr__(self, '_table', table)

    def at(self, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(tool point (3,), its d/dsigma (3,), joints q (7,), dq/dsigma (7,)) at sigma, as
        `ToolPath.at` and `JointPath.at` give them."""
        if self._table is None:
            return (*self.tool_path.at(sigma), *self.joint_path.at(sigma))
        intervals = len(self._steps)
        s = min(max(sigma, 0.0), 1.0) * intervals
        i = min(int(s), intervals - 1)
        row = self._table[i] + (s - i) * self._steps[i]
        return row[:3], row[10:13], row[3:10], row[13:]


def joint_polyline_reference(
    kinematics: ArmKinematics,
    scenario: Scenario,
    config: PlannerConfig,
    vertices_rad: np.ndarray,
    label: str,
) -> Reference:
    """A joint-space polyline, its tool curve and its time-optimal timing (no IK: a few ms)."""
    pieces = np.linalg.norm(np.diff(vertices_rad, axis=0), axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(pieces)])
    sigma = np.linspace(0.0, 1.0, config.path_intervals + 1)
    at = sigma * cumulative[-1]
    q_path = np.column_stack(
        [np.interp(at, cumulative, vertices_rad[:, j]) for j in range(N_JOINTS)]
    )
    if len(vertices_rad) > 2:
        q_path = smooth_corners(q_path, round(config.corner_fraction * config.path_intervals))
    joint_path = JointPath(sigma, q_path)
    tool = ToolPath(np.array([kinematics.tool_position_at(q) for q in q_path]))
    speed_rad_s = config.speed_fraction * scenario.max_joint_speed_rad_s
    timing = time_optimal_timing(joint_path, speed_rad_s, speed_rad_s / config.ramp_s)
    return Reference(label, tool, joint_path, timing)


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
        self.active = np.array([j + 1 not in scenario.locked_joints_rad for j in range(N_JOINTS)])
        self.failed_joints: list[int] = []
        self.q_start_rad = np.array(scenario.q_initial_rad, dtype=float)
        self.q_goal_rad = np.array(scenario.q_target_rad, dtype=float)
        self.start_tool_m = self.kinematics.tool_position_at(self.q_start_rad)
        self.goal_tool_m = self.kinematics.tool_position_at(self.q_goal_rad)
        travel = np.abs(self.q_goal_rad - self.q_start_rad)[self.active]
        self.max_travel_rad = float(travel.max()) if travel.size else 0.0
        self.task_dimension = generic_rank(
            self.kinematics, self.active, self.q_start_rad, scenario.joint_limits_rad
        )
        self._update_active_limits()
        self.reference = reference or next(iter(self.candidate_references()))
        self._tau_s = 0.0
        self._rate = 1.0
        self._best_goal_error_m = math.inf
        self._best_error_time_s = 0.0
        self._progress_mark = (0.0, 0.0)  # (sigma, time) of the last real progress

    @property
    def lower_bound_s(self) -> float:
        """No plan can be faster: the largest joint travel at the speed limit."""
        return self.max_travel_rad / self.scenario.max_joint_speed_rad_s

    def _task_basis(self, J_active: np.ndarray) -> np.ndarray:
        """Orthonormal basis (3, r) of the task subspace at this configuration."""
        if self.task_dimension >= 3:
            return _IDENTITY_3
        u, _, _ = np.linalg.svd(J_active, full_matrices=True)
        return u[:, : self.task_dimension]

    @property
    def tool_path(self) -> ToolPath:
        """The tool path being tracked."""
        return self.reference.tool_path

    @property
    def timing(self) -> PathTiming:
        """The timing of the reference."""
        return self.reference.timing

    def candidate_references(self) -> Iterator[Reference]:
        """References to choose from, in order of preference.

        First the shortest clear tool polyline and its blends with the tool curve of the
        joint-space line (short tool paths; their joint paths are swept once with the IK). Then the
        joint-space line itself, and last a joint-space polyline around the obstacles from the
        search (joint_space_search), for obstacles the null space alone cannot avoid.
        """
        cfg, s, k = self.config, self.scenario, self.kinematics
        k.update(self.q_start_rad)
        basis = self._task_basis(k.tool_jacobian()[:, self.active])
        first_moving = int(np.argmax(self.active)) if self.active.any() else N_JOINTS - 1
        origins = k.origins_m
        reach = float(np.sum(np.linalg.norm(np.diff(origins[first_moving + 1 :], axis=0), axis=1)))
        tool_radius = s.robot.segment_radius_m[-1] + s.safety_threshold_m
        obstacles = [(o.geometry, o.transform_at(0.0)) for o in self.obstacles]
        vertices = plan_tool_path(
            self.start_tool_m,
            self.goal_tool_m,
            basis,
            tool_radius,
            obstacles,
            origins[first_moving + 1],
            0.95 * reach,
        )
        shortest = polyline_samples(vertices, cfg.path_intervals).points_m
        line = self._joint_polyline(np.array([self.q_start_rad, self.q_goal_rad]), 'joint line')
        speed_rad_s = cfg.speed_fraction * s.max_joint_speed_rad_s
        for blend in cfg.blend_candidates:
            path = ToolPath((1.0 - blend) * line.tool_path.points_m + blend * shortest)
            joint_path = sweep_joint_path(
                k,
                path,
                self.q_start_rad,
                self.q_goal_rad,
                self.active,
                self._task_basis,
                s.joint_limits_rad,
            )
            timing = time_optimal_timing(joint_path, speed_rad_s, speed_rad_s / cfg.ramp_s)
            k.update(self.q_start_rad)
            yield Reference(f'tool blend {blend:g}', path, joint_path, timing)
        yield line
        yield from self._searched_candidate()

    def _joint_polyline(self, vertices_rad: np.ndarray, label: str) -> Reference:
        return joint_polyline_reference(
            self.kinematics, self.scenario, self.config, vertices_rad, label
        )

    def _searched_candidate(self) -> Iterator[Reference]:
        """A reference around the obstacles from the joint-space search (none without any)."""
        cfg, s, k = self.config, self.scenario, self.kinematics
        if not self.obstacles or not cfg.avoid_obstacles:
            return
        margin_m = cfg.plan_clearance_fraction * s.safety_threshold_m
        time_scale = 1.0 / cfg.speed_fraction  # the time law runs a little under the limit
        # Moving obstacles are checked over a window around the planned passing time: the
        # executed timing differs from the estimate (ramps, corners, escape slow-downs).
        moving = any(o.is_moving for o in self.obstacles)

        def clear(q: np.ndarray, t_s: float) -> bool:
            k.update(q)
            p_a, p_b = k.segment_endpoints_m()
            t_plan = t_s * time_scale
            if not moving:
                return self.index.query(p_a, p_b, t_plan).h_dmin_m >= margin_m
            window_s = cfg.moving_time_window_s + cfg.moving_time_window_fraction * t_plan
            return all(
                self.index.query(p_a, p_b, max(t, 0.0)).h_dmin_m >= margin_m
                for t in (t_plan - window_s, t_plan, t_plan + window_s)
            )

        q_saved = k.q_rad.copy()
        vertices = search_joint_path(
            self.q_start_rad,
            self.q_goal_rad,
            self.active,
            s.joint_limits_rad,
            s.max_joint_speed_rad_s,
            clear,
        )
        k.update(q_saved)
        if vertices is not None and len(vertices) > 2:
            yield self._joint_polyline(vertices, f'joint search ({len(vertices) - 2} via points)')

    def refusal(self) -> str | None:
        """Why the task cannot be done safely, decided before any motion; None when it can."""
        s = self.scenario
        for label, q in (('start', self.q_start_rad), ('target', self.q_goal_rad)):
            outside = joints_outside_limits(s, q)
            if outside:
                return (
                    f'refused: {label} configuration outside the joint limits (joints {outside})'
                )
            mismatched = locked_joint_mismatches(s, q)
            if mismatched:
                return (
                    f'refused: {label} configuration moves locked joints {mismatched} (locked at '
                    f'{[round(math.degrees(s.locked_joints_rad[j]), 6) for j in mismatched]} deg)'
                )
        # The start is checked against every obstacle where it is now; the target only against
        # the static ones: a moving obstacle that passes the target region at some time is for the
        # plan to time around, not a reason to refuse.
        static = [i for i, o in enumerate(self.obstacles) if not o.is_moving]
        static_index = PreselectedDistanceIndex(
            s.robot.segment_radius_m, [self.obstacles[i] for i in static], s.safety_threshold_m
        )
        for label, q, index, names in (
            ('start', self.q_start_rad, self.index, list(range(len(self.obstacles)))),
            ('target', self.q_goal_rad, static_index, static),
        ):
            self.kinematics.update(q)
            p_a, p_b = self.kinematics.segment_endpoints_m()
            report = index.query(p_a, p_b, 0.0)
            if report.h_dmin_m < 0.0:
                pair = report.pairs[0]
                return (
                    f'refused: {label} configuration in collision (segment '
                    f'{pair.segment_index} with obstacle {names[pair.obstacle_index]}, '
                    f'clearance {pair.clearance_m:.4f} m)'
                )
        if self.lower_bound_s > s.time_limit_s:
            return (
                f'refused: target unreachable within time_limit_s={s.time_limit_s:g}: the '
                f'largest joint travel needs at least {self.lower_bound_s:.1f} s'
            )
        self.kinematics.update(self.q_start_rad)
        return None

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
        cfg, s = self.config, self.scenario
        dt = cfg.control_period_s
        q = np.asarray(q_rad, dtype=float)
        k = self.kinematics
        k.update(q)
        p_a, p_b = k.segment_endpoints_m()
        report = self.index.query(p_a, p_b, t_s)
        tool = k.tool_position_m
        goal_error = _norm(tool - self.goal_tool_m)

        sigma, dsigma = self.timing.at(self._tau_s)
        x_ref, dx_dsigma, q_ref, dq_dsigma = self.reference.at(sigma)
        tool_error = _norm(x_ref - tool)

        if report.h_dmin_m < 0.0 and cfg.avoid_obstacles:
            return self._hold(
                report,
                PlanStatus.FAILED,
                f'collision: clearance {report.h_dmin_m:.4f} m, holding',
                tool_error,
                goal_error,
                sigma,
            )
        if sigma >= 1.0:
            held = self._end_of_path(t_s, q, report, tool_error, goal_error)
            if held is not None:
                return held
        elif sigma > self._progress_mark[0] + 1e-3:
            self._progress_mark = (sigma, t_s)
        elif t_s - self._progress_mark[1] > cfg.path_stall_s:
            return self._hold(
                report,
                PlanStatus.FAILED,
                f'stalled on the path at {100 * sigma:.1f}% for {cfg.path_stall_s:g} s, holding',
                tool_error,
                goal_error,
                sigma,
            )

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
            basis = self._task_basis(J_tool)  # (3, r)
            J_task, x_dot = basis.T @ J_tool, basis.T @ x_dot  # (r, n), (r,)
        qdot_posture = dq_dsigma * (dsigma * self._rate) + cfg.posture_gain_1_s * posture_error
        critical = self._critical_points(report) if report.pairs and cfg.avoid_obstacles else None
        qdot = escape_velocity_ik(J_task, x_dot, qdot_posture, critical, self.gains)
        room = cfg.limit_step_fraction / dt
        qdot = project_safe(
            qdot,
            critical,
            self.gains,
            room * (self._lower_rad - q_working),
            room * (self._upper_rad - q_working),
        )
        speed_limit_rad_s = cfg.command_speed_fraction * s.max_joint_speed_rad_s
        qdot, scale = scale_to_speed_limit(qdot, speed_limit_rad_s)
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

    def _end_of_path(
        self,
        t_s: float,
        q: np.ndarray,
        report: DistanceReport,
        tool_error: float,
        goal_error: float,
    ) -> StepOutput | None:
        """Past the end of the path: reached, stalled, or None to keep closing the error."""
        cfg, s = self.config, self.scenario
        joint_error = np.abs(q - self.q_goal_rad)[self.active]
        max_joint_error = float(joint_error.max()) if joint_error.size else 0.0
        # With a failed joint the target configuration is out of reach by definition: the task
        # is then the tool position alone.
        joints_done = (
            bool(self.failed_joints)
            or max_joint_error <= cfg.reach_fraction * s.goal_joint_tolerance_rad
        )
        if goal_error <= cfg.reach_fraction * s.goal_tolerance_m and joints_done:
            return self._hold(
                report, PlanStatus.REACHED, self._reached_reason(), tool_error, goal_error, 1.0
            )
        if goal_error < self._best_goal_error_m - 1e-4:
            self._best_goal_error_m, self._best_error_time_s = goal_error, t_s
            return None
        if t_s - self._best_error_time_s <= cfg.stall_time_s:
            return None
        if goal_error <= s.goal_tolerance_m and self.failed_joints:
            return self._hold(
                report, PlanStatus.REACHED, self._reached_reason(), tool_error, goal_error, 1.0
            )
        return self._hold(
            report,
            PlanStatus.FAILED,
            f'stalled: tool {goal_error:.4f} m from the target for {cfg.stall_time_s:g} s, '
            'holding',
            tool_error,
            goal_error,
            1.0,
        )

    def _reached_reason(self) -> str:
        if not self.failed_joints:
            return 'reached'
        return f'reached the target tool position with failed joints {self.failed_joints}'

    def _hold(
        self,
        report: DistanceReport,
        status: PlanStatus,
        reason: str,
        tool_error: float,
        goal_error: float,
        sigma: float,
    ) -> StepOutput:
        return StepOutput(
            np.zeros(N_JOINTS),
            status,
            reason,
            report.h_dmin_m,
            tool_error,
            goal_error,
            sigma,
            1.0,
            report,
        )
