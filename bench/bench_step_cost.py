"""How long does one control step of the escape-velocity planner take? (issue 5, item 1)

Run: `source env.sh && python bench/bench_step_cost.py [--quick] [--repetitions N]`

One control step is exactly `EscapeVelocityPlanner.step(t, q)`: FK, the pre-selected distance
index, Jacobians and the IK solve. Each task is planned once (runner.choose_reference on the
scene with only the obstacles in the way); its closed-loop trajectory is then replayed through a
fresh planner of the full scene (with the clutter obstacles too) `repetitions` times, timing
every step. The plain pseudo-inverse tracker (no avoidance) and numpy's pinv of a 3x7 matrix are
timed between those replays as baselines, so ratios hold when the shared machine's speed drifts;
Pinocchio FK + joint Jacobians are timed once as a building block. Where a target is missed a
cProfile of one replay says where the time goes.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import pstats
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from bench_common import SCENARIO_DIR, markdown_table, stats_us, time_call_s
from scene_generator import random_scene

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.planner import EscapeVelocityPlanner, PlannerConfig, Reference
from hrm_planner.runner import choose_reference
from hrm_planner.scenario import Scenario, load_scenario, parse_scenario

SEED = 11
ISSUE_PINV_US = 23.0  # numpy.linalg.pinv(3x7) on this machine, as the issue measured it
# (label, obstacles in the way, clutter obstacles, p50 target [us], p99 target [us])
SEVEN_DOF_TASKS = (
    ('7-DOF, 1 obstacle', 1, 0, None, None),
    ('7-DOF, 10 obstacles', 3, 7, 80.0, 250.0),
    ('7-DOF, 100 obstacles', 3, 97, None, None),
    ('7-DOF, 1000 obstacles', 3, 997, 150.0, None),
)


@dataclass(frozen=True)
class StepTask:
    """A scene, the reference planned for it and the closed-loop trajectory to replay."""

    label: str
    scenario: Scenario
    reference: Reference
    t_s: list[float]
    q_rad: list[list[float]]
    target_p50_us: float | None
    target_p99_us: float | None


def build_tasks(quick: bool) -> list[StepTask]:
    """The planar paper task and the 7-DOF scenes, each with its planned reference."""
    config = PlannerConfig()
    tasks = []
    paper = load_scenario(SCENARIO_DIR / 'paper_fig4.yaml')
    plans: list[tuple[str, Scenario, Scenario, Any, Any]] = [
        ('planar paper task (paper_fig4)', paper, paper, None, None)]
    for label, in_way, clutter, p50, p99 in SEVEN_DOF_TASKS:
        if quick and clutter > 7:
            continue
        base = parse_scenario(random_scene(SEED, n_obstacles=in_way))
        full = parse_scenario(random_scene(SEED, n_obstacles=in_way, n_clutter=clutter))
        plans.append((label, base, full, p50, p99))
    for label, base, full, p50, p99 in plans:
        reference, refusal, _, record = choose_reference(base, config)
        if reference is None or record is None:
            raise RuntimeError(f'{label}: no reference ({refusal})')
        t_s, q_rad = record.t_s, record.q_rad
        if quick:
            t_s, q_rad = t_s[:40], q_rad[:40]
        tasks.append(StepTask(label, full, reference, t_s, q_rad, p50, p99))
    return tasks


def replay_s(task: StepTask, config: PlannerConfig) -> tuple[list[float], int]:
    """Step times of one replay through a fresh planner, and the steps with critical pairs."""
    return _replay(EscapeVelocityPlanner(task.scenario, config, task.reference), task)


def _replay(planner: EscapeVelocityPlanner, task: StepTask) -> tuple[list[float], int]:
    times = []
    critical = 0
    perf = time.perf_counter
    for t, q in zip(task.t_s, task.q_rad, strict=True):
        q_array = np.array(q)
        started = perf()
        out = planner.step(t, q_array)
        times.append(perf() - started)
        critical += bool(out.report.pairs)
    return times, critical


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
            lambda: pin.computeJointJacobians(model, data, q), repetitions),
    }


def profile_table(task: StepTask, config: PlannerConfig, top: int = 14) -> str:
    """cProfile of one replay: the functions with the most own time, per step."""
    planner = EscapeVelocityPlanner(task.scenario, config, task.reference)
    profiler = cProfile.Profile()
    profiler.enable()
    _replay(planner, task)
    profiler.disable()
    steps = len(task.t_s)
    stats = pstats.Stats(profiler)
    entries = []
    for (filename, line, name), (_, calls, own_s, cum_s, _) in stats.stats.items():  # type: ignore[attr-defined]
        where = filename.rsplit('/', 1)[-1]
        entries.append((own_s, f'{where}:{line}({name})', calls / steps, own_s, cum_s))
    entries.sort(reverse=True)
    rows = [(f, round(c, 2), own * 1e6 / steps, cum * 1e6 / steps)
            for _, f, c, own, cum in entries[:top]]
    return markdown_table(('function', 'calls/step', 'own us/step', 'cumulative us/step'), rows)


def run(quick: bool = False, repetitions: int = 5) -> str:
    """All step-cost tables as markdown."""
    repetitions = 1 if quick else repetitions
    tasks = build_tasks(quick)
    avoid, floor = PlannerConfig(), PlannerConfig(avoid_obstacles=False)
    gc.collect()
    pinv_matrix = np.random.default_rng(0).normal(size=(3, 7))
    rows, misses = [], []
    for task in tasks:
        ours: list[float] = []
        plain: list[float] = []
        pinv: list[float] = []
        critical = 0
        for _ in range(repetitions):  # interleaved, so all three see the same machine
            times, critical = replay_s(task, avoid)
            ours += times
            plain += replay_s(task, floor)[0]
            pinv += time_call_s(lambda: np.linalg.pinv(pinv_matrix), 100 if quick else 1000)
        s, b, p = stats_us(ours), stats_us(plain), stats_us(pinv)
        speed_scale = p['p50'] / ISSUE_PINV_US  # > 1: the machine is slower than the issue's
        verdicts = []
        for name, target in (('p50', task.target_p50_us), ('p99', task.target_p99_us)):
            if target is None:
                continue
            met = 'met' if s[name] <= target else 'MISSED'
            scaled = 'met' if s[name] <= target * speed_scale else 'MISSED'
            verdicts.append(f'{name} {met} (<= {target:g}; at this speed <= '
                            f'{target * speed_scale:.0f}: {scaled})')
        if any('MISSED' in v for v in verdicts):
            misses.append(task)
        rows.append((task.label, len(task.scenario.obstacles), s['n'],
                     f'{100.0 * critical / len(task.t_s):.0f}%', s['p50'], s['p99'], s['max'],
                     b['p50'], b['p99'], p['p50'], s['p50'] / p['p50'],
                     '; '.join(verdicts) or '-'))
    blocks = building_blocks_s(200 if quick else 5000)
    block_rows = [(name, stats_us(v)['p50'], stats_us(v)['p99']) for name, v in blocks.items()]
    parts = [
        '### Planner step cost (one `EscapeVelocityPlanner.step`)',
        '',
        f'{repetitions} replays of each closed-loop trajectory, every step timed; times in us. '
        '"with pairs" = steps where the index reported pairs under the threshold (escape term '
        'active). Floor = the same planner with `avoid_obstacles=False` (plain pseudo-inverse), '
        'timed interleaved in the same process.',
        '',
        markdown_table(('task', 'obstacles', 'steps timed', 'with pairs', 'p50', 'p99', 'max',
                        'floor p50', 'floor p99', 'pinv(3x7) p50', 'p50 in pinv units',
                        'targets'), rows),
        '',
        'Building blocks in the same process (us): ',
        '',
        markdown_table(('block', 'p50', 'p99'), block_rows),
        '',
        f'pinv(3x7) p50 is timed between the replays of each task (the shared host\'s speed '
        f'drifts during the run); the issue quotes it at {ISSUE_PINV_US:g} us on this machine, '
        'so "at this speed" scales each target by the ratio measured with that task.',
    ]
    for task in misses:
        parts += ['', f'Profile of one replay of "{task.label}" ({len(task.t_s)} steps, '
                  'cProfile adds overhead to every call; read the shares):', '',
                  profile_table(task, avoid)]
    return '\n'.join(parts)


def main(argv: list[str]) -> None:
    """Command line entry: print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--repetitions', type=int, default=5)
    args = parser.parse_args(argv)
    print(run(args.quick, args.repetitions))


if __name__ == '__main__':
    main(sys.argv[1:])
