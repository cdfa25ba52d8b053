"""Our escape-velocity planner against pink, NEO and the plain pseudo-inverse floor (issue 5,
item 3).

Run: `source env.sh && python bench/bench_peers.py [--quick] [--scenes N] [--workers W]`

Every planner runs every scene (the shipped scenarios and N seeded random 7-DOF scenes) in the
same worker process, one after the other, and every trajectory is scored by the one independent
checker (`trajectory_check.check_trajectory`: FK from the D-H table, coal clearance at and between
samples, limits, speeds, final errors). Success = the checker's `ok`. Ours and the floor run the
full `runner.run_scenario` (a prefix committed in milliseconds, then the reference chosen by
closed-loop simulation: that planning is in the "wall per scene" and whole-compute columns, not
in a control step). Scenes are spread over W worker
processes (each scene whole in one), so step times of all planners are measured side by side.
The peers run with `peers.PINK_TUNED` / `peers.NEO_TUNED`, chosen by tune_peers.py on other seeds.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import time
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from bench_common import SCENARIO_DIR, markdown_table, stats_us
from peers import NEO_TUNED, PINK_TUNED, NeoPeer, PeerError, PinkPeer, run_peer
from scene_generator import random_scene

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.runner import run_scenario
from hrm_planner.scenario import Scenario, parse_scenario
from hrm_planner.trajectory_check import check_trajectory

PLANNERS = ('ours (escape velocity)', PinkPeer.name, NeoPeer.name, 'floor (plain pseudo-inverse)')
SEED_BASE = 1000


Outcome = tuple[list, list, list, str, float, float, float]
"""t_s, q_rad, step wall times, reason, planning CPU [s], execution CPU [s], response CPU [s]
(to the first command)."""


def _ours(config: PlannerConfig) -> Callable[[Scenario], Outcome]:
    def run(scenario: Scenario) -> Outcome:
        record = run_scenario(scenario, config)
        planning = record.planning_cpu_s if math.isfinite(record.planning_cpu_s) else 0.0
        # The executed steps are the winner's simulation, inside the selection's CPU: on the
        # rig they run again while moving, so the total counts them twice (runner docstring).
        return (
            record.t_s,
            record.q_rad,
            record.step_time_s,
            record.reason,
            planning,
            float(sum(record.step_cpu_s)),
            record.response_cpu_s,
        )

    return run


def _peer(make: Callable[[Scenario], Any]) -> Callable[[Scenario], Outcome]:
    def run(scenario: Scenario) -> Outcome:
        result = run_peer(make, scenario)
        first_step_s = result.step_cpu_s[0] if result.step_cpu_s else 0.0
        return (
            result.t_s,
            result.q_rad,
            result.step_time_s,
            result.reason,
            result.setup_cpu_s,
            float(sum(result.step_cpu_s)),
            result.setup_cpu_s + first_step_s,
        )

    return run


def scene_job(job: tuple[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """All planners on one scene, each scored by the checker: one row per planner."""
    warnings.simplefilter('ignore')
    label, data = job
    scenario = parse_scenario(data)
    runners = dict(
        zip(
            PLANNERS,
            (  # the peers with their settings tuned by tune_peers.py
                _ours(PlannerConfig()),
                _peer(functools.partial(PinkPeer, **PINK_TUNED)),
                _peer(functools.partial(NeoPeer, **NEO_TUNED)),
                _ours(PlannerConfig(avoid_obstacles=False)),
            ),
            strict=True,
        )
    )
    rows = []
    for name, runner in runners.items():
        started = time.perf_counter()
        try:
            t_s, q_rad, steps, reason, planning_s, execution_s, response_s = runner(scenario)
        except PeerError as error:
            q0 = list(scenario.q_initial_rad)
            t_s, q_rad, steps, reason = [0.0], [q0], [], f'peer error: {error}'
            planning_s = execution_s = response_s = 0.0
        wall = time.perf_counter() - started
        check = check_trajectory(data, t_s, q_rad)  # the checker reads the scene itself
        rows.append(
            {
                'scene': label,
                'planner': name,
                'ok': check.ok,
                'reason': reason,
                'collision': check.collision,
                'min_clearance_m': check.min_clearance_m,
                'tool_path_m': check.tool_path_length_m,
                'duration_s': check.duration_s,
                'steps_s': steps,
                'wall_s': wall,
                'moved': len(t_s) > 1,
                'planning_s': planning_s,
                'execution_s': execution_s,
                'response_s': response_s,
            }
        )
    return rows


def jobs(quick: bool, scenes: int) -> list[tuple[str, dict[str, Any]]]:
    """(label, scenario mapping): shipped scenarios, then seeded random scenes."""
    import yaml

    shipped = sorted(SCENARIO_DIR.glob('*.yaml'))
    if quick:
        shipped = [p for p in shipped if p.stem == 'free_7dof_three_obstacles']
    out = [(p.stem, yaml.safe_load(p.read_text())) for p in shipped]
    for seed in range(SEED_BASE, SEED_BASE + scenes):
        data = random_scene(seed)
        if quick:  # a short task: half the joint travel
            q0 = np.array(data['q_initial_deg'])
            data['q_target_deg'] = (q0 + 0.3 * (np.array(data['q_target_deg']) - q0)).tolist()
            data['obstacles'] = []
        out.append((f'random {seed}', data))
    return out


def _fmt_clearance(value: float) -> str:
    return 'no obstacles' if math.isinf(value) else f'{1000 * value:.1f} mm'


def aggregate(rows: list[dict[str, Any]], planners: tuple[str, ...]) -> tuple[list, dict]:
    """One table row per planner over the given result rows, and the numbers for the targets."""
    table, numbers = [], {}
    for name in planners:
        mine = [r for r in rows if r['planner'] == name]
        if not mine:
            continue
        ok = [r for r in mine if r['ok']]
        steps = [s for r in mine for s in r['steps_s']]
        st = stats_us(steps)
        clearances = [r['min_clearance_m'] for r in mine if math.isfinite(r['min_clearance_m'])]
        totals = [r['planning_s'] + r['execution_s'] for r in mine]
        numbers[name] = {
            'success': len(ok) / len(mine),
            'collisions': sum(r['collision'] for r in mine),
            'p50_us': st['p50'],
            'total_p50_s': float(np.median(totals)),
            'total_p90_s': float(np.percentile(totals, 90)),
            'response_p50_s': float(np.median([r['response_s'] for r in mine])),
            'response_p99_s': float(np.percentile([r['response_s'] for r in mine], 99)),
        }
        table.append(
            (
                name,
                len(mine),
                f'{len(ok)} ({100 * len(ok) / len(mine):.0f}%)',
                numbers[name]['collisions'],
                _fmt_clearance(min(clearances)) if clearances else '-',
                _fmt_clearance(float(np.median(clearances))) if clearances else '-',
                float(np.median([r['tool_path_m'] for r in ok])) if ok else '-',
                float(np.median([r['duration_s'] for r in ok])) if ok else '-',
                st['p50'],
                st['p99'],
                float(np.median([r['wall_s'] for r in mine])),
            )
        )
    return table, numbers


def compute_table(rows: list[dict[str, Any]], planners: tuple[str, ...]) -> list[tuple]:
    """Process CPU per scene, planning beside execution and their total, median and p90."""
    table = []
    for name in planners:
        mine = [r for r in rows if r['planner'] == name]
        if not mine:
            continue
        planning = [r['planning_s'] for r in mine]
        execution = [r['execution_s'] for r in mine]
        totals = [p + e for p, e in zip(planning, execution, strict=True)]
        response = [1e3 * r['response_s'] for r in mine]
        table.append(
            (
                name,
                f'{np.median(response):.1f}',
                f'{np.percentile(response, 99):.1f}',
                f'{np.median(planning):.3f}',
                f'{np.percentile(planning, 90):.3f}',
                f'{np.median(execution):.3f}',
                f'{np.percentile(execution, 90):.3f}',
                f'{np.median(totals):.3f}',
                f'{np.percentile(totals, 90):.3f}',
            )
        )
    return table


COMPUTE_HEADERS = (
    'planner',
    'response: CPU to the first command [ms] p50',
    'p99',
    'planning CPU [s] p50',
    'p90',
    'execution CPU [s] p50',
    'p90',
    '**total CPU [s] p50**',
    'p90',
)

HEADERS = (
    'planner',
    'scenes',
    'success (checker ok)',
    'scenes with collision',
    'min clearance (worst scene)',
    'min clearance (median scene)',
    'tool path [m] (median, successes)',
    'duration [s] (median, successes)',
    'step p50 [us]',
    'step p99 [us]',
    'wall per scene [s] (median)',
)


def run(quick: bool = False, scenes: int = 100, workers: int | None = None) -> str:
    """The comparison tables as markdown."""
    scenes = 2 if quick else scenes
    workers = 1 if quick else (workers or os.cpu_count() or 1)
    job_list = jobs(quick, scenes)
    started = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(scene_job, job_list))
    else:
        results = [scene_job(job) for job in job_list]
    wall = time.perf_counter() - started
    rows = [row for result in results for row in result]
    shipped_rows = [r for r in rows if not r['scene'].startswith('random')]
    random_rows = [r for r in rows if r['scene'].startswith('random')]
    per_shipped = [
        (
            r['scene'],
            r['planner'],
            r['ok'],
            r['collision'],
            _fmt_clearance(r['min_clearance_m']),
            r['tool_path_m'],
            r['duration_s'],
            stats_us(r['steps_s'])['p50'],
            r['reason'][:60],
        )
        for r in shipped_rows
    ]
    random_table, numbers = aggregate(random_rows, PLANNERS)
    parts = [
        '### Peers side by side',
        '',
        f'{len(job_list)} scenes ({len(job_list) - scenes} shipped, {scenes} seeded random '
        f'7-DOF scenes, seeds {SEED_BASE}..{SEED_BASE + scenes - 1}), {workers} worker '
        f'process(es), {wall:.0f} s wall. Every trajectory scored by `check_trajectory`.',
        '',
        '#### Shipped scenarios',
        '',
        markdown_table(
            (
                'scenario',
                'planner',
                'ok',
                'collision',
                'min clearance',
                'tool path [m]',
                'duration [s]',
                'step p50 [us]',
                'reason',
            ),
            per_shipped,
        ),
        '',
        f'#### {scenes} random scenes',
        '',
        markdown_table(HEADERS, random_table),
        '',
        f'#### Whole compute per scene ({scenes} random scenes, process CPU seconds)',
        '',
        'Response: from the call to the first joint command (ours: the committed prefix, '
        'or the whole selection when no prefix is taken; a peer: its set-up and first step). '
        'Planning: ours = the prefix and the reference selection (closed-loop simulation of '
        'the candidates and the joint-space search, the winner included); a peer = building '
        'its model and '
        'solver from the scenario. Execution: the control steps of the executed motion. Ours '
        "reuses the winner's simulation as its execution, so on the rig its total is what "
        'the table says; offline the process spent the planning column only.',
        '',
        markdown_table(COMPUTE_HEADERS, compute_table(random_rows, PLANNERS)),
    ]
    ours = numbers.get(PLANNERS[0])
    peer_numbers = [numbers[p] for p in PLANNERS[1:3] if p in numbers]
    if ours and peer_numbers:
        best_success = max(p['success'] for p in peer_numbers)
        best_collisions = min(p['collisions'] for p in peer_numbers)
        fastest = min(p['p50_us'] for p in peer_numbers)
        ratio = fastest / ours['p50_us']
        fewer = ours['collisions'] < best_collisions or ours['collisions'] == 0
        parts += [
            '',
            'Targets on the random scenes:',
            '',
            f'- success rate {100 * ours["success"]:.0f}% vs best peer '
            f'{100 * best_success:.0f}%: '
            f'{"met" if ours["success"] >= best_success else "MISSED"}',
            f'- scenes with collision {ours["collisions"]} vs fewest of the peers '
            f'{best_collisions}: '
            f'{"met" if fewer else "MISSED"}'
            + (
                ' (none anywhere: fewer is not possible)'
                if ours['collisions'] == best_collisions == 0
                else ' (target: fewer)'
            ),
            f'- step p50 {ours["p50_us"]:.0f} us vs fastest peer {fastest:.0f} us: '
            f'{ratio:.1f}x lower, {"met" if ratio >= 5.0 else "MISSED"} (target >= 5x)',
        ]
        parts += [
            f'- response p50 {1e3 * ours["response_p50_s"]:.1f} ms, p99 '
            f'{1e3 * ours["response_p99_s"]:.1f} ms: '
            f'{"met" if ours["response_p50_s"] <= 0.030 else "MISSED"} / '
            f'{"met" if ours["response_p99_s"] <= 0.150 else "MISSED"} '
            '(targets: p50 <= 30 ms, p99 <= 150 ms)'
        ]
        pink = numbers.get(PinkPeer.name)
        if pink:
            for key, label in (('total_p50_s', 'median'), ('total_p90_s', 'p90')):
                share = ours[key] / pink[key] if pink[key] > 0 else math.inf
                parts.append(
                    f'- whole compute ({label}) {ours[key]:.3f} s vs pink {pink[key]:.3f} s: '
                    f"{share:.2f}x pink's, {'met' if share <= 1 / 3 else 'MISSED'} "
                    '(target <= 1/3)'
                )
    return '\n'.join(parts)


def main(argv: list[str]) -> None:
    """Command line entry: print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--scenes', type=int, default=100)
    parser.add_argument('--workers', type=int, default=None)
    args = parser.parse_args(argv)
    print(run(args.quick, args.scenes, args.workers))


if __name__ == '__main__':
    main(sys.argv[1:])
