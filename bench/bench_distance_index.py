"""How does the cost of a distance query grow with the obstacle count, per index? (issue 5, item 2)

Run: `source env.sh && python bench/bench_distance_index.py [--quick] [--plot PATH]`

The pre-selected index (paper sec. 2.4) against brute-force exact all pairs and against the
"traditional" marker-point index, on the same configurations (a closed-loop run of the planner
through a seeded random 7-DOF scene, nearest-to-obstacle configurations first) with 1 to 1000
obstacles (3 in the way, the rest clutter around the arm). The three are timed back to back on
each configuration; the slow ones stop after a time budget per obstacle count. Agreement: where
the true (brute-force) minimum is below the threshold, the largest |H_dmin - true minimum|.
"""

from __future__ import annotations

import argparse
import gc
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
from bench_common import BENCH_DIR, markdown_table, stats_us
from scene_generator import random_scene

from hrm_planner.distance_index import (
    BruteForceDistanceIndex,
    DistanceReport,
    MarkerPointDistanceIndex,
    PreselectedDistanceIndex,
)
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.runner import choose_reference
from hrm_planner.scenario import parse_scenario

SEED = 11
COUNTS = (1, 3, 10, 30, 100, 300, 1000)
INDICES = ('pre-selected', 'brute force', 'marker points')


def configurations(quick: bool) -> tuple[dict, list[np.ndarray], list[float]]:
    """The scene with 1000 obstacles and the configurations of a planned run, nearest first."""
    clutter = max(COUNTS) - 3
    base = parse_scenario(random_scene(SEED, n_obstacles=3))
    _, _, _, record = choose_reference(base, PlannerConfig())
    if record is None:
        raise RuntimeError('no closed-loop run for the distance benchmark scene')
    kinematics = ArmKinematics(base.robot)
    brute = BruteForceDistanceIndex(
        base.robot.segment_radius_m, base.obstacles, base.safety_threshold_m
    )
    samples = []
    for t, q in zip(record.t_s, record.q_rad, strict=True):
        kinematics.update(np.array(q))
        samples.append((brute.min_clearance_m(*kinematics.segment_endpoints_m(), t), t, q))
    samples.sort(key=lambda s: s[0])
    count = 6 if quick else 120
    picked = samples[: count // 2] + samples[count // 2 :: max(1, len(samples) // count)]
    picked = picked[:count]
    scene = random_scene(SEED, n_obstacles=3, n_clutter=clutter)
    return scene, [np.array(q) for _, _, q in picked], [t for _, t, _ in picked]


def run(quick: bool = False, plot_path: Path | None = BENCH_DIR / 'index_scaling.png') -> str:
    """The scaling table (and the plot) as markdown."""
    scene_data, qs, ts = configurations(quick)
    counts = (1, 10) if quick else COUNTS
    budget_s = 0.2 if quick else 2.0
    rows = []
    curves: dict[str, list[float]] = {name: [] for name in INDICES}
    calls_curve: dict[str, list[float]] = {name: [] for name in INDICES}
    for n in counts:
        scenario = parse_scenario({**scene_data, 'obstacles': scene_data['obstacles'][:n]})
        radii, threshold = scenario.robot.segment_radius_m, scenario.safety_threshold_m
        indices = {
            'pre-selected': PreselectedDistanceIndex(radii, scenario.obstacles, threshold),
            'brute force': BruteForceDistanceIndex(radii, scenario.obstacles, threshold),
            'marker points': MarkerPointDistanceIndex(radii, scenario.obstacles, threshold),
        }
        kinematics = ArmKinematics(scenario.robot)
        times: dict[str, list[float]] = {name: [] for name in INDICES}
        calls: dict[str, list[int]] = {name: [] for name in INDICES}
        reports: dict[str, list[DistanceReport | None]] = {name: [] for name in INDICES}
        spent = dict.fromkeys(INDICES, 0.0)
        # One pass per index, garbage collected first: interleaved with the baselines' thousands
        # of pair objects, the pre-selected query would be timed with their collections.
        for name, index in indices.items():
            gc.collect()
            for q, t in zip(qs, ts, strict=True):
                kinematics.update(q)
                p_a, p_b = kinematics.segment_endpoints_m()
                if name != 'pre-selected' and spent[name] > budget_s and len(times[name]) >= 3:
                    reports[name].append(None)
                    continue
                started = time.perf_counter()
                report = index.query(p_a, p_b, t)
                elapsed = time.perf_counter() - started
                spent[name] += elapsed
                times[name].append(elapsed)
                calls[name].append(report.narrowphase_calls)
                reports[name].append(report)
        agreement = {}
        for name in ('pre-selected', 'marker points'):
            worst, safe_mismatch = 0.0, 0
            for mine, truth in zip(reports[name], reports['brute force'], strict=True):
                if mine is None or truth is None:
                    continue
                safe_mismatch += mine.safe != truth.safe
                if math.isfinite(truth.h_dmin_m) and math.isfinite(mine.h_dmin_m):
                    worst = max(worst, abs(mine.h_dmin_m - truth.h_dmin_m))
            agreement[name] = (worst, safe_mismatch)
        for name in INDICES:
            s = stats_us(times[name])
            mean_calls = float(np.mean(calls[name]))
            curves[name].append(s['p50'])
            calls_curve[name].append(mean_calls)
            if name == 'brute force':
                agree = 'reference'
            else:
                worst, mismatch = agreement[name]
                agree = f'{worst:.2e} m, {mismatch} safe-flag mismatches'
            rows.append((n, name, s['n'], s['p50'], s['p99'], mean_calls, agree))
    table = markdown_table(
        (
            'obstacles',
            'index',
            'queries',
            'p50 [us]',
            'p99 [us]',
            'narrowphase calls (mean)',
            'max |H_dmin - true| below threshold',
        ),
        rows,
    )
    pre = curves['pre-selected']
    growth = (
        f'Growth of the pre-selected index from {counts[0]} to {counts[-1]} obstacles '
        f'({counts[-1] // counts[0]}x): p50 x{pre[-1] / pre[0]:.2f}; brute force '
        f'x{curves["brute force"][-1] / curves["brute force"][0]:.1f}.'
    )
    if plot_path is not None:
        _plot(counts, curves, calls_curve, plot_path)
    return '\n'.join(
        [
            '### Distance index scaling',
            '',
            f'{len(qs)} configurations of a planned run (nearest to the obstacles first); the '
            f'brute-force and marker-point indices stop after {budget_s:g} s per obstacle count '
            '(at least 3 queries). Agreement over the configurations all indices evaluated.',
            '',
            table,
            '',
            growth,
            '' if plot_path is None else f'\n![index scaling]({plot_path.name})',
        ]
    )


def _plot(
    counts: tuple[int, ...],
    curves: dict[str, list[float]],
    calls: dict[str, list[float]],
    path: Path,
) -> None:
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for name in INDICES:
        left.loglog(counts, curves[name], marker='o', label=name)
        right.loglog(counts, np.maximum(calls[name], 0.1), marker='o', label=name)
    left.set(xlabel='obstacles', ylabel='time per query p50 [us]', title='query time')
    right.set(
        xlabel='obstacles',
        ylabel='narrowphase calls per query (mean)',
        title='exact distance calls',
    )
    for axis in (left, right):
        axis.grid(True, which='both', alpha=0.3)
        axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main(argv: list[str]) -> None:
    """Command line entry: print the table, write the plot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--plot', type=Path, default=BENCH_DIR / 'index_scaling.png')
    args = parser.parse_args(argv)
    print(run(args.quick, args.plot))


if __name__ == '__main__':
    main(sys.argv[1:])
