"""Run a scenario in simulated time (no ROS graph) and build the result of the format.

The joints are ideal integrators of the commanded velocity, sampled at the control period; the
planner is the same object the notebook node runs online.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from hrm_planner import admission
from hrm_planner.distance_index import BruteForceDistanceIndex
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.planner import EscapeVelocityPlanner
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.progress import PlanStatus
from hrm_planner.reference import Reference, candidate_references, joint_polyline_reference
from hrm_planner.scenario import JointFailure, Scenario, resolve_scenario

ProgressCallback = Callable[[float, float], None]  # (simulated time [s], progress 0..1)


@dataclass
class RunRecord:
    """The trajectory of one run and what the planner said about it."""

    scenario: Scenario
    success: bool
    reason: str
    t_s: list[float] = field(default_factory=list)
    q_rad: list[list[float]] = field(default_factory=list)
    qdot_rad_s: list[list[float]] = field(default_factory=list)
    min_clearance_m: list[float] = field(default_factory=list)  # true minimum, every sample
    step_time_s: list[float] = field(default_factory=list)  # wall time of each control step
    step_cpu_s: list[float] = field(default_factory=list)  # process CPU of each control step
    planning_cpu_s: float = math.nan  # process CPU of the reference selection (see run_scenario)
    response_cpu_s: float = math.nan  # process CPU from the task to its first command
    final_position_error_m: float = math.nan
    cut_short: bool = False  # still running when a deadline before the time limit ended it
    lower_bound_s: float = math.nan
    tool_path_m: list[list[float]] = field(default_factory=list)
    candidates: list[CandidateOutcome] = field(default_factory=list)

    def to_result(self) -> dict[str, Any]:
        """The result JSON of the scenario format (plus a few documented extras)."""
        steps = np.array(self.step_time_s) if self.step_time_s else np.zeros(1)
        clearance = [c for c in self.min_clearance_m if math.isfinite(c)]
        return {
            'scenario': self.scenario.name,
            'success': self.success,
            'reason': self.reason,
            't_s': self.t_s,
            'q_rad': self.q_rad,
            'min_clearance_m': min(clearance) if clearance else None,
            'final_position_error_m': _finite_or_none(self.final_position_error_m),
            'step_time_s': {
                'mean': float(steps.mean()),
                'p50': float(np.percentile(steps, 50)),
                'p99': float(np.percentile(steps, 99)),
                'max': float(steps.max()),
            },
            'planning_s': _finite_or_none(self.planning_cpu_s),
            'response_s': _finite_or_none(self.response_cpu_s),
            'execution_s': float(sum(self.step_cpu_s)),
            'duration_s': self.t_s[-1] if self.t_s else 0.0,
            'lower_bound_s': _finite_or_none(self.lower_bound_s),
            'tool_path_m': self.tool_path_m,
            'candidates': [asdict(c) for c in self.candidates],
            'scenario_resolved': resolve_scenario(self.scenario),
        }


def _finite_or_none(value: float) -> float | None:
    """JSON has no NaN: an undefined number is written as null."""
    return value if math.isfinite(value) else None


def refusal_result(
    name: str, reason: str, q_rad: list[list[float]], scenario_resolved: dict[str, Any] | None
) -> dict[str, Any]:
    """A refusal of the format, decided before any motion; q_rad is [q_initial] when known."""
    return {
        'scenario': name,
        'success': False,
        'reason': reason,
        't_s': [0.0],
        'q_rad': q_rad,
        'min_clearance_m': None,
        'final_position_error_m': None,
        'step_time_s': {'mean': 0.0, 'p50': 0.0, 'p99': 0.0, 'max': 0.0},
        'planning_s': None,
        'execution_s': 0.0,
        'scenario_resolved': scenario_resolved,
    }


@dataclass(frozen=True)
class CandidateOutcome:
    """How one candidate reference did in closed-loop simulation."""

    label: str
    success: bool
    reason: str
    duration_s: float
    tool_path_length_m: float
    min_h_dmin_m: float


def simulate(
    scenario: Scenario,
    config: PlannerConfig,
    reference: Reference,
    progress: ProgressCallback | None = None,
    deadline_s: float | None = None,
) -> RunRecord:
    """Execute one reference in closed loop; the joints integrate the commanded velocity.

    The run ends at the scenario's time limit, or at `deadline_s` when that comes first.
    """
    planner = EscapeVelocityPlanner(scenario, config, reference)
    dt = planner.config.control_period_s
    record = RunRecord(
        scenario,
        False,
        '',
        lower_bound_s=admission.lower_bound_s(scenario),
        tool_path_m=reference.tool_path.points_m[
            :: max(1, len(reference.tool_path.points_m) // 60)
        ].tolist(),
    )
    q = np.array(scenario.q_initial_rad, dtype=float)
    failures = sorted(scenario.joint_failures, key=lambda f: f.t_s)
    end_s = scenario.time_limit_s if deadline_s is None else min(deadline_s, scenario.time_limit_s)
    steps = math.floor(end_s / dt + 1e-9)
    status, reason = PlanStatus.FAILED, f'time limit {end_s:g} s reached'
    for k in range(steps + 1):
        t = k * dt
        while failures and failures[0].t_s <= t:
            planner.fail_joint(failures.pop(0).joint)
        started, started_cpu = time.perf_counter(), time.process_time()
        out = planner.step(t, q)
        record.step_cpu_s.append(time.process_time() - started_cpu)
        record.step_time_s.append(time.perf_counter() - started)
        record.t_s.append(round(t, 9))
        record.q_rad.append(q.tolist())
        record.qdot_rad_s.append(out.qdot_rad_s.tolist())
        record.min_clearance_m.append(out.h_dmin_m)
        if progress is not None:
            progress(t, out.progress)
        if out.status is not PlanStatus.RUNNING or k == steps:
            if out.status is not PlanStatus.RUNNING:
                status, reason = out.status, out.reason
            elif end_s < scenario.time_limit_s:
                record.cut_short = True
            else:
                last = planner.monitor.at_time_limit(
                    q, out.goal_error_m, planner.active, planner.failed_joints
                )
                if last is not None:
                    status, reason = last.status, last.reason
            break
        q = q + out.qdot_rad_s * dt
    record.success = status is PlanStatus.REACHED
    record.reason = reason
    record.final_position_error_m = float(
        np.linalg.norm(
            planner.kinematics.tool_position_at(np.array(record.q_rad[-1])) - planner.goal_tool_m
        )
    )
    return record


def choose_reference(
    scenario: Scenario,
    config: PlannerConfig,
    progress: ProgressCallback | None = None,
) -> tuple[Reference | None, str | None, list[CandidateOutcome], RunRecord | None]:
    """Simulate every candidate reference and pick one: (reference, refusal, outcomes, record).

    Candidates come in order of preference (reference.candidate_references); the first run that
    reaches the target within max_time_ratio x the lower bound is taken; else the fastest run that
    reaches it; else, without collision, a run the deadline cut short before one that stopped
    (it may still get there in the time the scenario allows), closest to the goal first.
    """
    refusal = admission.refusal(scenario)
    if refusal is not None:
        return None, refusal, [], None
    budget_s = config.max_time_ratio * admission.lower_bound_s(scenario) + 1e-9
    deadline_s = 2.0 * budget_s + 20.0  # a candidate slower than this is not worth finishing
    runs = []
    for reference in candidate_references(scenario, config):
        until_s = _deadline_s(reference, deadline_s)
        record = simulate(scenario, config, reference, progress, until_s)
        outcome = CandidateOutcome(
            reference.label,
            record.success,
            record.reason,
            record.t_s[-1],
            reference.tool_path.length_m,
            min(record.min_clearance_m),
        )
        runs.append((reference, outcome, record))
        if outcome.success and outcome.duration_s <= budget_s:
            break  # candidates come in order of preference: the first good one is taken
    reached = [r for r in runs if r[1].success]
    if reached and reached[-1][1].duration_s <= budget_s:
        best = reached[-1]
    elif reached:
        best = min(reached, key=lambda r: r[1].duration_s)
    else:
        best = min(
            runs, key=lambda r: (r[1].min_h_dmin_m < 0.0, not r[2].cut_short, _shortfall(r[2]))
        )
        if best[2].cut_short:  # give the pick all the time the scenario allows
            best = (best[0], best[1], simulate(scenario, config, best[0], progress))
    return best[0], None, [r[1] for r in runs], best[2]


def _deadline_s(reference: Reference, deadline_s: float) -> float:
    """When a candidate's simulation is cut short: at `deadline_s` (from the straight-line
    lower bound), or later for a reference whose own time law is longer (a detour around an
    obstacle that blocks every straight motion): a table scene's searched path of 80 s was cut
    at 45 s, and the run then went on with a blocked candidate."""
    return max(deadline_s, 2.0 * reference.timing.duration_s + 20.0)


def _shortfall(record: RunRecord) -> float:
    """How far a run ended from the goal, in tolerances (tool position or joints, the larger)."""
    s = record.scenario
    joint_error_rad = float(np.max(np.abs(np.array(record.q_rad[-1]) - s.q_target_rad)))
    return max(
        record.final_position_error_m / s.goal_tolerance_m,
        joint_error_rad / s.goal_joint_tolerance_rad,
    )


@dataclass(frozen=True)
class Prefix:
    """The committed start of a task (plan_prefix): the joint line's closed-loop run from the
    initial configuration; its first `steps` control steps are executed before the plan."""

    reference: Reference
    record: RunRecord  # simulated for 2 x steps (or until it reached the target)
    steps: int

    @property
    def reached(self) -> bool:
        """The prefix's run reached the target: there is nothing left to plan."""
        return self.record.success

    @property
    def commit_s(self) -> float:
        """When the plan of the rest takes over (the prefix runs on [0, commit_s))."""
        return self.record.t_s[self.steps]

    @property
    def q_commit_rad(self) -> np.ndarray:
        """The configuration the prefix reaches at commit_s (the rest is planned from it)."""
        return np.array(self.record.q_rad[self.steps])


def plan_prefix(scenario: Scenario, config: PlannerConfig) -> Prefix | str | None:
    """A task's prefix, its refusal ('refused: ...'), or None when none is taken.

    Choosing a reference simulates every candidate in closed loop: about a second of CPU. The
    arm need not wait for it: the joint-space line towards the target (a few ms to build) is
    run by the same controller for `config.commit_s`, taken when its simulation stays clear
    (every clearance above the stop distance, the controller still running) for twice that
    long, while the selection plans the rest from where the prefix ends. During the ramp of
    its time law the prefix moves each joint by at most half the speed limit x commit_s.
    None (select first, as without staging) when commit_s is 0, for the obstacle-blind
    tracker, when the prefix comes near a collision or stops, or when a joint fails during it.
    """
    steps = round(config.commit_s / config.control_period_s)
    if steps <= 0 or not config.avoid_obstacles:
        return None
    refusal = admission.refusal(scenario)
    if refusal is not None:
        return refusal
    line_vertices = np.array([scenario.q_initial_rad, scenario.q_target_rad], dtype=float)
    line = joint_polyline_reference(
        ArmKinematics(scenario.robot), scenario, config, line_vertices, 'joint line (prefix)'
    )
    horizon_s = 2 * steps * config.control_period_s
    if any(f.t_s <= horizon_s for f in scenario.joint_failures):
        return None
    record = simulate(scenario, config, line, deadline_s=horizon_s)
    ran_through = len(record.t_s) == 2 * steps + 1
    clear = min(record.min_clearance_m) > config.stop_distance_m
    if not clear or not (record.success or ran_through):
        return None
    if record.success and len(record.t_s) <= steps:
        return Prefix(line, record, len(record.t_s) - 1)
    travel_rad = np.abs(scenario.q_target_rad - np.array(record.q_rad[steps])).max()
    if travel_rad / scenario.max_joint_speed_rad_s > scenario.time_limit_s - record.t_s[steps]:
        return None  # the rest would not fit the time limit: the whole selection decides
    return Prefix(line, record, steps)


def continuation(scenario: Scenario, prefix: Prefix) -> Scenario:
    """The task left after the prefix, on a clock restarted at commit_s: from the prefix's end
    configuration, moving obstacles where they are then, failures and time limit shifted."""
    shift_s = prefix.commit_s
    obstacles = tuple(
        dataclasses.replace(
            o,
            position_m=tuple(
                float(p + v * shift_s) for p, v in zip(o.position_m, o.velocity_m_s, strict=True)
            ),
        )
        for o in scenario.obstacles
    )
    failures = tuple(JointFailure(f.joint, f.t_s - shift_s) for f in scenario.joint_failures)
    return dataclasses.replace(
        scenario,
        q_initial_rad=prefix.q_commit_rad,
        obstacles=obstacles,
        joint_failures=failures,
        time_limit_s=scenario.time_limit_s - shift_s,
    )


def _joined(scenario: Scenario, prefix: Prefix, rest: RunRecord) -> RunRecord:
    """The prefix's executed steps followed by the rest's run, on the task's clock."""
    head, k = prefix.record, prefix.steps
    shift_s = prefix.commit_s
    reason = rest.reason
    if reason.startswith('time limit '):  # the rest's clock starts at commit_s
        reason = f'time limit {scenario.time_limit_s:g} s reached'
    return RunRecord(
        scenario,
        rest.success,
        reason,
        t_s=head.t_s[:k] + [round(shift_s + t, 9) for t in rest.t_s],
        q_rad=head.q_rad[:k] + rest.q_rad,
        qdot_rad_s=head.qdot_rad_s[:k] + rest.qdot_rad_s,
        min_clearance_m=head.min_clearance_m[:k] + rest.min_clearance_m,
        step_time_s=head.step_time_s[:k] + rest.step_time_s,
        step_cpu_s=head.step_cpu_s[:k] + rest.step_cpu_s,
        final_position_error_m=rest.final_position_error_m,
        lower_bound_s=head.lower_bound_s,
        tool_path_m=head.tool_path_m[:1] + rest.tool_path_m,
    )


def _outcome(label: str, record: RunRecord, reference: Reference) -> CandidateOutcome:
    return CandidateOutcome(
        label,
        record.success,
        record.reason,
        record.t_s[-1],
        reference.tool_path.length_m,
        min(record.min_clearance_m),
    )


def run_scenario(
    scenario: Scenario,
    config: PlannerConfig | None = None,
    progress: ProgressCallback | None = None,
) -> RunRecord:
    """Plan and execute a scenario in simulated time: the prefix (plan_prefix), then the
    reference chosen by simulation (choose_reference) from where the prefix ends.

    The returned record carries the true minimum clearance of every sample (brute force, all
    pairs), not only the pre-selected index the controller used.

    Compute is reported as process CPU seconds: `response_cpu_s` from the call to the first
    command (the prefix; without one, the whole selection); `planning_cpu_s` the prefix and
    the whole selection (every candidate's closed-loop simulation and search, the winner's
    included: what the notebook spends planning); `step_cpu_s` the control steps of the
    executed motion (what it spends while moving). Offline the executed motion is the
    simulations', reused rather than run twice, so this process spent less than the sum: the
    sum is what a run on the rig costs.
    """
    config = config or PlannerConfig()
    started_cpu = time.process_time()
    prefix = plan_prefix(scenario, config)
    response_cpu_s = time.process_time() - started_cpu
    if isinstance(prefix, str):
        refusal, outcomes, record = prefix, [], None
    elif prefix is not None and prefix.reached:
        refusal, record = None, prefix.record
        outcomes = [_outcome(prefix.reference.label, record, prefix.reference)]
    elif prefix is not None:
        shift = prefix.commit_s

        def shifted(t_s: float, progress_01: float) -> None:
            progress(shift + t_s, progress_01)

        _, refusal, outcomes, rest = choose_reference(
            continuation(scenario, prefix), config, shifted if progress else None
        )
        if rest is None:  # cannot happen after the checks of plan_prefix; never silent
            k = prefix.steps
            rest = RunRecord(
                scenario,
                False,
                f'stopped after the prefix: {refusal}',
                t_s=[0.0],
                q_rad=[prefix.record.q_rad[k]],
                qdot_rad_s=[[0.0] * len(prefix.record.q_rad[k])],
                min_clearance_m=[prefix.record.min_clearance_m[k]],
                step_time_s=[0.0],
                step_cpu_s=[0.0],
            )
            refusal = None
        record = _joined(scenario, prefix, rest)
        outcomes = [_outcome(prefix.reference.label, prefix.record, prefix.reference), *outcomes]
    else:
        _, refusal, outcomes, record = choose_reference(scenario, config, progress)
        response_cpu_s = math.nan
    planning_cpu_s = time.process_time() - started_cpu
    if math.isnan(response_cpu_s):
        response_cpu_s = planning_cpu_s
    if refusal is not None or record is None:
        q = np.array(scenario.q_initial_rad, dtype=float)
        return RunRecord(
            scenario,
            False,
            refusal or 'refused: no candidate reference',
            t_s=[0.0],
            q_rad=[q.tolist()],
            planning_cpu_s=planning_cpu_s,
            response_cpu_s=response_cpu_s,
        )
    record.candidates = outcomes
    record.planning_cpu_s = planning_cpu_s
    record.response_cpu_s = response_cpu_s
    checker = PlanningChecker(scenario)
    record.min_clearance_m = [
        checker.min_clearance_m(np.array(q), t)
        for t, q in zip(record.t_s, record.q_rad, strict=True)
    ]
    return record


class PlanningChecker:
    """True minimum clearance of a configuration (all pairs, exact), for records and plots."""

    def __init__(self, scenario: Scenario) -> None:
        self._kinematics = ArmKinematics(scenario.robot)
        self._index = BruteForceDistanceIndex(
            scenario.robot.segment_radius_m,
            [Obstacle(o) for o in scenario.obstacles],
            scenario.safety_threshold_m,
        )

    def min_clearance_m(self, q_rad: np.ndarray, t_s: float) -> float:
        """Smallest clearance of any moving segment to any obstacle [m] (inf without obstacles)."""
        self._kinematics.update(q_rad)
        p_a, p_b = self._kinematics.segment_endpoints_m()
        return self._index.min_clearance_m(p_a, p_b, t_s)
