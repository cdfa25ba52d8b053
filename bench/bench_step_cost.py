"""How long does one control step of the escape-velocity planner take while it is avoiding?
(issue 5, item 1; issue 10, target 3)

Run: `source env.sh && python bench/bench_step_cost.py [--quick] [--repetitions N]`

One control step is exactly `EscapeVelocityPlanner.step(t, q)`: FK, the pre-selected distance
index, Jacobians and the IK solve. A scene whose obstacles stay outside the threshold times only
the plain path, so the 7-DOF scenes here are built to keep the escape term busy:
- active scene: a seeded start and target (scene_generator, no obstacles) and the reference the
  planner chooses for them; then ACTIVE_OBSTACLES obstacles are added one at a time, each beside
  a moving link at a step of the current closed-loop run (FREE_STEP_WEIGHT times likelier a step
  without a critical pair yet; of PLACEMENT_DRAWS draws the one covering most such steps wins),
  a fraction ACTIVE_CLEARANCE_FRACTION of the threshold away from the link, nowhere on that run
  closer than MIN_CLEARANCE_FRACTION of it and clear of the start and target; the run is
  simulated again (runner.simulate, same reference: obstacles the plan did not know about)
  after each one and must still reach the target;
- clutter scenes: the active scene plus small obstacles drawn around the arm, each at least
  CLUTTER_MARGIN_M beyond the threshold from every link along the active run, up to 100 and
  1000 obstacles.
The planar paper task (paper_fig4 with its chosen reference, locked joints) is kept as a row of
its own; it rarely has a pair. Each scene's closed loop is run once with `runner.simulate`; its
executed states are then replayed through a fresh planner `repetitions` times, every step timed
in wall time (the targets) and thread CPU time (waiting while other work on the shared host
runs is not counted; time the hypervisor steals still is). The replay must repeat the closed
loop's commands bit for bit, so the timed steps are those of the closed loop. The fraction of
steps with a critical pair and the obstacles that were ever inside the threshold are counted in
the replay, not assumed. The plain pseudo-inverse tracker (avoid_obstacles=False) on the same
executed states and numpy's pinv of a 3x7 matrix are timed between those replays as baselines,
so ratios hold when the machine's speed drifts. Where a target is missed a cProfile of one
replay of the active scene says where the time goes.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import pstats
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from bench_common import SCENARIO_DIR, markdown_table, stats_us, time_call_s
from scene_generator import random_scene

from hrm_planner.distance_index import PreselectedDistanceIndex
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.planner import EscapeVelocityPlanner
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.reference import Reference
from hrm_planner.runner import RunRecord, choose_reference, simulate
from hrm_planner.scenario import Scenario, load_scenario, parse_scenario

SEED = 11
ISSUE_PINV_US = 23.0  # numpy.linalg.pinv(3x7) on this machine, as the issue measured it
ACTIVE_OBSTACLES = 10
ACTIVE_CLEARANCE_FRACTION = (0.3, 0.7)  # of the threshold: how far from the link it is placed
MIN_CLEARANCE_FRACTION = 0.2  # of the threshold: nowhere on the current run closer than this
MIN_STEPS_INSIDE = 5  # a placed obstacle is inside the threshold for at least this many steps
PLACEMENT_DRAWS = 12  # candidate placements per added obstacle; the best one is simulated
FREE_STEP_WEIGHT = 4.0  # placements are drawn this much more often at steps without pairs
MAX_PLACEMENT_ROUNDS = 20  # rounds of draws before the scene is given up
CLUTTER_MARGIN_M = 0.02  # clutter stays this far beyond the threshold from the active run
CLUTTER_SIZE_M = (0.01, 0.04)  # sphere radius / half the cube side
# (label, total obstacles, p50 target [us], p99 target [us]); the first is the active scene
SEVEN_DOF_ROWS = (
    ('7-DOF active, 10 obstacles', ACTIVE_OBSTACLES, 80.0, 250.0),
    ('7-DOF active + clutter, 100 obstacles', 100, None, None),
    ('7-DOF active + clutter, 1000 obstacles', 1000, 150.0, None),
)


@dataclass(frozen=True)
class StepTask:
    """A scene, the reference it tracks and its closed-loop run (whose states are replayed)."""

    label: str
    scenario: Scenario
    reference: Reference
    record: RunRecord
    config: PlannerConfig  # the config of the run
    target_p50_us: float | None
    target_p99_us: float | None


@dataclass
class Replay:
    """What one replay measured: step times and how much avoidance each step did."""

    times_s: list[float] = field(default_factory=list)  # wall time of each step
    cpu_s: list[float] = field(default_factory=list)  # thread CPU time of each step
    pairs: list[int] = field(default_factory=list)  # critical pairs of each step
    obstacles_inside: set[int] = field(default_factory=set)  # ever under the threshold


def _endpoints_m(
    kinematics: ArmKinematics, q_rad: list[list[float]]
) -> tuple[np.ndarray, np.ndarray]:
    """Segment endpoints of each configuration: p_a (m, 8, 3), p_b (m, 8, 3)."""
    starts, ends = [], []
    for q in q_rad:
        kinematics.update(np.array(q))
        p_a, p_b = kinematics.segment_endpoints_m()
        starts.append(p_a.copy())
        ends.append(p_b.copy())
    return np.array(starts), np.array(ends)


def _axis_distance_m(p_a_m: np.ndarray, p_b_m: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    """Distance of each point (k, 3) to each segment axis (..., 3): shape (k, ...)."""
    axis = p_b_m - p_a_m
    length_sq = np.maximum(np.sum(axis * axis, axis=-1), 1e-18)
    offset = points_m.reshape((-1,) + (1,) * (p_a_m.ndim - 1) + (3,)) - p_a_m
    u = np.clip(np.sum(offset * axis, axis=-1) / length_sq, 0.0, 1.0)
    return np.linalg.norm(offset - u[..., None] * axis, axis=-1)


def _active_shape(rng: np.random.Generator) -> dict[str, Any]:
    """A sphere, box or capsule of the sizes scene_generator uses, position still unset."""
    shape = ('sphere', 'box', 'capsule')[int(rng.integers(3))]
    if shape == 'sphere':
        return {'shape': 'sphere', 'radius_m': round(float(rng.uniform(0.03, 0.08)), 3)}
    rpy = [round(float(v), 1) for v in rng.uniform(-90, 90, 3)]
    if shape == 'box':
        return {
            'shape': 'box',
            'size_m': [round(float(v), 3) for v in rng.uniform(0.04, 0.12, 3)],
            'rpy_deg': rpy,
        }
    return {
        'shape': 'capsule',
        'radius_m': round(float(rng.uniform(0.02, 0.05)), 3),
        'length_m': round(float(rng.uniform(0.05, 0.2)), 3),
        'rpy_deg': rpy,
    }


def _bounding_radius_m(shape: dict[str, Any]) -> float:
    """Radius of the sphere about the obstacle frame that holds the shape (as obstacles.py)."""
    if shape['shape'] == 'sphere':
        return float(shape['radius_m'])
    if shape['shape'] == 'box':
        return 0.5 * float(np.linalg.norm(shape['size_m']))
    return 0.5 * float(shape['length_m']) + float(shape['radius_m'])


def _steps_inside(
    scene: dict[str, Any],
    obstacle: dict[str, Any],
    kinematics: ArmKinematics,
    record: RunRecord,
    ends_m: tuple[np.ndarray, np.ndarray],
) -> np.ndarray | None:
    """Per step of the run, whether `obstacle` is inside the threshold; None when it comes
    closer than MIN_CLEARANCE_FRACTION of the threshold or is inside it at the start or target."""
    scenario = parse_scenario({**scene, 'obstacles': [obstacle]})
    threshold_m, radii_m = scenario.safety_threshold_m, scenario.robot.segment_radius_m
    index = PreselectedDistanceIndex(radii_m, [Obstacle(scenario.obstacles[0])], threshold_m)
    for q in (scenario.q_initial_rad, scenario.q_target_rad):
        kinematics.update(q)
        if index.query(*kinematics.segment_endpoints_m(), 0.0).pairs:
            return None
    p_a, p_b = ends_m
    reach_m = np.asarray(radii_m) + _bounding_radius_m(obstacle) + threshold_m  # (8,)
    near = np.flatnonzero(
        np.any(
            _axis_distance_m(p_a[:, 1:], p_b[:, 1:], np.array(obstacle['position_m']))[0]
            < reach_m[1:],
            axis=1,
        )
    )
    inside = np.zeros(len(record.t_s), dtype=bool)
    for step in near.tolist():
        h_dmin_m = index.query(p_a[step], p_b[step], record.t_s[step]).h_dmin_m
        if h_dmin_m < MIN_CLEARANCE_FRACTION * threshold_m:
            return None
        inside[step] = h_dmin_m < threshold_m
    return inside


def _placement(
    rng: np.random.Generator, scene: dict[str, Any], record: RunRecord, kinematics: ArmKinematics
) -> list[dict[str, Any]]:
    """Candidate obstacles beside the arm along the run, best first: most steps newly inside
    the threshold, then most steps inside. The steps are drawn FREE_STEP_WEIGHT times more often
    where the run has no critical pair yet."""
    scenario = parse_scenario(scene)
    threshold_m, radii_m = scenario.safety_threshold_m, scenario.robot.segment_radius_m
    covered = np.isfinite(np.array(record.min_clearance_m))  # h_dmin is inf without pairs
    weights = np.where(covered, 1.0, FREE_STEP_WEIGHT)
    ends_m = _endpoints_m(kinematics, record.q_rad)
    candidates = []
    for _ in range(PLACEMENT_DRAWS):
        step = int(rng.choice(len(weights), p=weights / weights.sum()))
        segment = int(rng.integers(2, 8))  # the links that move with more than joint 1
        p_a, p_b = ends_m[0][step, segment], ends_m[1][step, segment]
        point = p_a + rng.uniform(0.15, 0.85) * (p_b - p_a)
        away = rng.normal(size=3)
        axis = p_b - p_a
        if float(axis @ axis) > 1e-12:
            away -= axis * float(away @ axis) / float(axis @ axis)  # perpendicular to the link
        away /= np.linalg.norm(away)
        obstacle = _active_shape(rng)
        distance_m = (
            radii_m[segment]
            + _bounding_radius_m(obstacle)
            + rng.uniform(*ACTIVE_CLEARANCE_FRACTION) * threshold_m
        )
        obstacle['position_m'] = [round(float(v), 4) for v in point + distance_m * away]
        inside = _steps_inside(scene, obstacle, kinematics, record, ends_m)
        if inside is None or int(inside.sum()) < MIN_STEPS_INSIDE:
            continue
        candidates.append((int(np.sum(inside & ~covered)), int(inside.sum()), obstacle))
    candidates.sort(key=lambda c: (-c[0], -c[1]))
    return [c[2] for c in candidates]


def active_scene(seed: int, config: PlannerConfig) -> tuple[dict[str, Any], Reference, RunRecord]:
    """The active-avoidance scene, its reference and its closed-loop run (see the module doc)."""
    scene = random_scene(seed, n_obstacles=0)
    scene['name'] = f'active_avoidance_{seed}'
    reference, refusal, _, record = choose_reference(parse_scenario(scene), config)
    if reference is None or record is None:
        raise RuntimeError(f'active scene {seed}: no reference ({refusal})')
    rng = np.random.default_rng([seed, 3])
    kinematics = ArmKinematics(parse_scenario(scene).robot)
    for _ in range(MAX_PLACEMENT_ROUNDS):
        if len(scene['obstacles']) == ACTIVE_OBSTACLES:
            return scene, reference, record
        for obstacle in _placement(rng, scene, record, kinematics):
            trial = {**scene, 'obstacles': [*scene['obstacles'], obstacle]}
            run = simulate(parse_scenario(trial), config, reference)
            if run.success:
                scene, record = trial, run
                break
    raise RuntimeError(f'active scene {seed}: placed only {len(scene["obstacles"])} obstacles')


def with_clutter(
    seed: int, scene: dict[str, Any], record: RunRecord, total: int
) -> dict[str, Any]:
    """The scene plus small spheres and cubes around the arm up to `total` obstacles, each
    CLUTTER_MARGIN_M beyond the threshold from every link along the run."""
    scenario = parse_scenario(scene)
    p_a, p_b = _endpoints_m(ArmKinematics(scenario.robot), record.q_rad)
    p_a, p_b = p_a[:, 1:].reshape(-1, 3), p_b[:, 1:].reshape(-1, 3)  # every moving link
    radii_m = np.tile(np.asarray(scenario.robot.segment_radius_m)[1:], len(record.q_rad))
    lower, upper = np.minimum(p_a, p_b).min(axis=0) - 0.4, np.maximum(p_a, p_b).max(axis=0) + 0.4
    rng = np.random.default_rng([seed, 4])
    clutter: list[dict[str, Any]] = []
    while len(scene['obstacles']) + len(clutter) < total:
        centers = rng.uniform(lower, upper, (64, 3))
        sizes = rng.uniform(*CLUTTER_SIZE_M, 64)
        cubes = rng.uniform(size=64) < 0.5
        bounding_m = np.where(cubes, np.sqrt(3.0) * sizes, sizes)
        clearance_m = (_axis_distance_m(p_a, p_b, centers) - radii_m).min(axis=1) - bounding_m
        far = clearance_m >= scenario.safety_threshold_m + CLUTTER_MARGIN_M
        for i in np.flatnonzero(far)[: total - len(scene['obstacles']) - len(clutter)].tolist():
            position = [round(float(v), 4) for v in centers[i]]
            size = float(sizes[i])
            clutter.append(
                {'shape': 'box', 'size_m': [round(2.0 * size, 3)] * 3, 'position_m': position}
                if cubes[i]
                else {'shape': 'sphere', 'radius_m': round(size, 3), 'position_m': position}
            )
    return {
        **scene,
        'name': f'{scene["name"]}_{total}',
        'obstacles': [*scene['obstacles'], *clutter],
    }


def build_tasks(quick: bool) -> list[StepTask]:
    """The 7-DOF active scenes and (not quick) the planar paper task, each with its closed-loop
    run."""
    config = PlannerConfig()
    tasks = []
    if not quick:
        paper = load_scenario(SCENARIO_DIR / 'paper_fig4.yaml')
        reference, refusal, _, record = choose_reference(paper, config)
        if reference is None or record is None:
            raise RuntimeError(f'paper_fig4: no reference ({refusal})')
        tasks.append(
            StepTask(
                'planar paper task (paper_fig4)', paper, reference, record, config, None, None
            )
        )
    scene, reference, record = active_scene(SEED, config)
    for label, total, p50, p99 in SEVEN_DOF_ROWS:
        full = parse_scenario(with_clutter(SEED, scene, record, total))
        run = simulate(full, config, reference)
        tasks.append(StepTask(label, full, reference, run, config, p50, p99))
    return tasks


def replay(task: StepTask, config: PlannerConfig) -> Replay:
    """Every executed state of the run through a fresh planner, each step timed (wall and this
    thread's CPU, which leaves out the time other processes ran instead).

    With the run's own config the commands must equal the run's: then these are its steps.
    """
    planner = EscapeVelocityPlanner(task.scenario, config, task.reference)
    check = config == task.config
    out = Replay()
    perf, cpu = time.perf_counter, time.thread_time
    for t, q, qdot in zip(task.record.t_s, task.record.q_rad, task.record.qdot_rad_s, strict=True):
        q_array = np.array(q)
        started_cpu = cpu()
        started = perf()
        step = planner.step(t, q_array)
        ended = perf()
        out.cpu_s.append(cpu() - started_cpu)
        out.times_s.append(ended - started)
        pairs = step.report.pairs
        out.pairs.append(len(pairs))
        out.obstacles_inside.update(p.obstacle_index for p in pairs)
        if check and step.qdot_rad_s.tolist() != qdot:
            raise RuntimeError(f'{task.label}: replay left the closed loop at t = {t} s')
    return out


def by_pair_count_table(
    pairs: list[int], ours_s: list[float], cpu_s: list[float], plain_s: list[float], cap: int
) -> str:
    """Step cost against the number of critical pairs (the escape term uses at most `cap`)."""
    counts = np.minimum(pairs, cap)
    rows = []
    for n in np.unique(counts).tolist():
        chosen = counts == n
        s = stats_us(np.asarray(ours_s)[chosen])
        rows.append(
            (
                f'{n}+' if n == cap else n,
                int(chosen.sum()),
                s['p50'],
                s['p99'],
                stats_us(np.asarray(cpu_s)[chosen])['p99'],
                stats_us(np.asarray(plain_s)[chosen])['p50'],
            )
        )
    return markdown_table(
        ('critical pairs', 'steps timed', 'p50', 'p99', 'p99 CPU', 'plain p50'), rows
    )


def building_blocks_s(repetitions: int) -> dict[str, list[float]]:
    """The issue's reference costs measured here and now: pinv(3x7), FK + Jacobians."""
    rng = np.random.default_rng(0)
    matrix = rng.normal(size=(3, 7))
    paper = load_scenario(SCENARIO_DIR / 'paper_fig4.yaml')
    kinematics = ArmKinematics(paper.robot)
    q = np.array(paper.q_initial_rad)
    model, data = kinematics.model, kinematics.data
    return {
        'numpy.linalg.pinv (3x7)': time_call_s(lambda: np.linalg.pinv(matrix), repetitions),
        'pin.computeJointJacobians (FK + J)': time_call_s(
            lambda: pin.computeJointJacobians(model, data, q), repetitions
        ),
    }


def profile_tables(task: StepTask, config: PlannerConfig, top: int = 14) -> tuple[str, str]:
    """cProfile of one replay, per step: the functions with the most own time, and the calls
    of the planner modules with the most cumulative time (where the step's time goes)."""
    profiler = cProfile.Profile()
    profiler.enable()
    replay(task, config)
    profiler.disable()
    steps = len(task.record.t_s)
    stats = pstats.Stats(profiler)
    entries = []
    for (filename, line, name), (_, calls, own_s, cum_s, _) in stats.stats.items():  # type: ignore[attr-defined]
        where = filename.rsplit('/', 1)[-1]
        entries.append(
            (
                f'{where}:{line}({name})',
                calls / steps,
                own_s * 1e6 / steps,
                cum_s * 1e6 / steps,
                'hrm_planner' in filename,
            )
        )
    headers = ('function', 'calls/step', 'own us/step', 'cumulative us/step')
    by_own = sorted(entries, key=lambda e: -e[2])[:top]
    by_cumulative = sorted((e for e in entries if e[4]), key=lambda e: -e[3])[:top]
    return (
        markdown_table(headers, [(f, round(c, 2), own, cum) for f, c, own, cum, _ in by_own]),
        markdown_table(
            headers, [(f, round(c, 2), own, cum) for f, c, own, cum, _ in by_cumulative]
        ),
    )


def run(quick: bool = False, repetitions: int = 5) -> str:
    """All step-cost tables as markdown."""
    repetitions = 1 if quick else repetitions
    tasks = build_tasks(quick)
    avoid, floor = PlannerConfig(), PlannerConfig(avoid_obstacles=False)
    gc.collect()
    pinv_matrix = np.random.default_rng(0).normal(size=(3, 7))
    rows, misses = [], []
    active_table = ''
    for task in tasks:
        ours, plain = Replay(), Replay()
        pinv: list[float] = []
        for _ in range(repetitions):  # interleaved, so all three see the same machine
            measured = replay(task, avoid)
            ours.times_s += measured.times_s
            ours.cpu_s += measured.cpu_s
            ours.pairs += measured.pairs
            ours.obstacles_inside |= measured.obstacles_inside
            plain.times_s += replay(task, floor).times_s
            pinv += time_call_s(lambda: np.linalg.pinv(pinv_matrix), 100 if quick else 1000)
        s, b, p = stats_us(ours.times_s), stats_us(plain.times_s), stats_us(pinv)
        speed_scale = p['p50'] / ISSUE_PINV_US  # > 1: the machine is slower than the issue's
        verdicts = []
        for name, target in (('p50', task.target_p50_us), ('p99', task.target_p99_us)):
            if target is None:
                continue
            met = 'met' if s[name] <= target else 'MISSED'
            scaled = 'met' if s[name] <= target * speed_scale else 'MISSED'
            verdicts.append(
                f'{name} {met} (<= {target:g}; at this speed <= '
                f'{target * speed_scale:.0f}: {scaled})'
            )
        if any('MISSED' in v for v in verdicts):
            misses.append(task)
        with_pairs = sum(n > 0 for n in ours.pairs)
        rows.append(
            (
                task.label,
                len(task.scenario.obstacles),
                s['n'],
                f'{100.0 * with_pairs / len(ours.pairs):.1f}%',
                len(ours.obstacles_inside),
                sum(ours.pairs) / max(with_pairs, 1),
                s['p50'],
                s['p99'],
                s['max'],
                stats_us(ours.cpu_s)['p99'],
                b['p50'],
                b['p99'],
                s['p50'] / b['p50'],
                p['p50'],
                '; '.join(verdicts) or '-',
            )
        )
        if task.label == SEVEN_DOF_ROWS[0][0]:
            active_table = by_pair_count_table(
                ours.pairs, ours.times_s, ours.cpu_s, plain.times_s, avoid.max_critical_points
            )
    blocks = building_blocks_s(200 if quick else 5000)
    block_rows = [(name, stats_us(v)['p50'], stats_us(v)['p99']) for name, v in blocks.items()]
    parts = [
        '### Planner step cost under active avoidance (one `EscapeVelocityPlanner.step`)',
        '',
        f"{repetitions} replays of each scene's closed-loop run (runner.simulate), every step "
        'timed; times in us. "with pairs" = steps where the index reported a critical pair '
        '(an obstacle under the threshold: escape term active); "inside" = obstacles that were '
        'under the threshold at some step; "pairs/step" = critical pairs per step with any; '
        '"p99 CPU" = p99 of the step\'s thread CPU time (leaves out the time other processes '
        "on the shared host ran instead; not the hypervisor's steal time). Plain = the "
        'tracker with `avoid_obstacles=False` on the same executed states (same index '
        'queries, no escape term), timed interleaved in the same process; "p50 / plain" is '
        'the ratio of the p50s.',
        '',
        markdown_table(
            (
                'task',
                'obstacles',
                'steps timed',
                'with pairs',
                'inside',
                'pairs/step',
                'p50',
                'p99',
                'max',
                'p99 CPU',
                'plain p50',
                'plain p99',
                'p50 / plain',
                'pinv(3x7) p50',
                'targets',
            ),
            rows,
        ),
        '',
        f'"{SEVEN_DOF_ROWS[0][0]}" by the number of critical pairs of the step (us):',
        '',
        active_table,
        '',
        'Building blocks in the same process (us): ',
        '',
        markdown_table(('block', 'p50', 'p99'), block_rows),
        '',
        f"pinv(3x7) p50 is timed between the replays of each task (the shared host's speed "
        f'drifts during the run); the issue quotes it at {ISSUE_PINV_US:g} us on this machine, '
        'so "at this speed" scales each target by the ratio measured with that task.',
    ]
    if misses:
        active = next(t for t in tasks if t.label == SEVEN_DOF_ROWS[0][0])
        by_own, by_cumulative = profile_tables(active, avoid)
        parts += [
            '',
            f'Profile of one replay of "{active.label}" ({len(active.record.t_s)} '
            'steps; cProfile adds overhead to every call, read the shares). Most own '
            'time:',
            '',
            by_own,
            '',
            'Planner calls by cumulative time:',
            '',
            by_cumulative,
        ]
    return '\n'.join(parts)


def main(argv: list[str]) -> None:
    """Command line entry: print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--quick', action='store_true', help='one replay, no paper task row (tests)'
    )
    parser.add_argument('--repetitions', type=int, default=5)
    args = parser.parse_args(argv)
    print(run(args.quick, args.repetitions))


if __name__ == '__main__':
    main(sys.argv[1:])
