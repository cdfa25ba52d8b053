"""Response time through the node graph over repeated instructions (the paper's Fig. 5 quantity).

Run: `source env.sh && python bench/bench_response.py [--quick] [--tasks N] [--factor F]`

One graph is brought up (lockstep, paced at real-time factor F, 1 by default: a rig operated in
real time), and the console runs N tasks one after the other on the air-bearing table, each
from where the previous one ended to a seeded random target (joints 3-5 within their limits, the
paper's obstacles in place; a target the planner would refuse is drawn again). For each task
the console's passive probe on the joint buses gives:
- START -> the first TRACK joint command on the joint bus, in simulated and in wall time;
- the task's upload (a new target) -> that command: the notebook's planning included.
Targets (issue 10): p50 <= 30 ms and p99 <= 100 ms, simulated and wall.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from bench_common import SCENARIO_DIR, console_task, markdown_table

from hrm_bringup.bringup import RunningGraph
from hrm_bringup.graph import GraphOptions
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.runner import plan_prefix
from hrm_planner.scenario import parse_scenario

SEED = 20261220
MOVE_DEG = (4.0, 10.0)  # each task moves joints 3-5 by this much (random sign), within limits
TARGET_P50_S, TARGET_P99_S = 0.030, 0.100


def task_chain(tasks: int, seed: int = SEED) -> list[dict[str, Any]]:
    """Scenario mappings, each starting at the previous target; none refused by the planner."""
    base = yaml.safe_load((SCENARIO_DIR / 'paper_fig4.yaml').read_text())
    rng = np.random.default_rng(seed)
    limits = {int(j): v for j, v in base['joint_limits_deg'].items()}
    q = list(base['q_initial_deg'])
    chain = []
    while len(chain) < tasks:
        target = list(q)
        for joint in (3, 4, 5):
            low, high = limits[joint]
            step = rng.uniform(*MOVE_DEG) * rng.choice((-1.0, 1.0))
            if not low + 1.0 <= q[joint - 1] + step <= high - 1.0:
                step = -step  # the limits are far wider than a move: the other way fits
            target[joint - 1] = float(q[joint - 1] + step)
        data = {
            **base,
            'name': f'response_{len(chain) + 1}',
            'q_initial_deg': [round(v, 4) for v in q],
            'q_target_deg': [round(v, 4) for v in target],
            'time_limit_s': 120,
        }
        if isinstance(plan_prefix(parse_scenario(data), PlannerConfig()), str):
            continue  # refused (target in collision): another target
        chain.append(data)
        q = data['q_target_deg']
    return chain


def run_chain(chain: list[dict[str, Any]], factor: float, folder: Path) -> list[dict[str, Any]]:
    """Every task through one graph: the console's summary of each."""
    first = chain[0]['q_initial_deg']
    options = GraphOptions(
        real_time_factor=factor,
        monitor=False,
        extra_participants=('operator_console',),
        initial_positions_rad=tuple(math.radians(v) for v in first),
    )
    summaries = []
    with RunningGraph(options, folder / 'logs', startup_timeout_s=120.0) as graph:
        died = graph.start()
        if died is not None:
            raise RuntimeError(f'{died.describe()} at start-up')
        for index, data in enumerate(chain):
            summaries.append(console_task(folder, index + 1, data, 300.0))
    return summaries


def _ms(value: float | None) -> str:
    return '-' if value is None else f'{1000 * value:.1f}'


def _stat(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def report(summaries: list[dict[str, Any]], factor: float, wall_s: float) -> str:
    """The per-task table and the percentiles against the targets, as markdown."""
    rows = [
        (
            i + 1,
            s.get('final_state'),
            _ms(s.get('response_sim_s')),
            _ms(s.get('response_wall_s')),
            _ms(s.get('task_response_sim_s')),
            _ms(s.get('task_response_wall_s')),
        )
        for i, s in enumerate(summaries)
    ]
    lines = [
        '### Response time through the graph',
        '',
        f'{len(summaries)} tasks in one graph (lockstep, real-time factor {factor:g}), '
        f'{wall_s:.0f} s wall with bring-up. Response = to the first TRACK joint command '
        "on the joint bus (the console's passive probe).",
        '',
        markdown_table(
            (
                'task',
                'end',
                'START -> command [ms sim]',
                '[ms wall]',
                'upload -> command [ms sim]',
                '[ms wall]',
            ),
            rows,
        ),
        '',
    ]
    for key, label in (
        ('response_sim_s', 'START -> command, sim'),
        ('response_wall_s', 'START -> command, wall'),
        ('task_response_sim_s', 'upload -> command (planning included), sim'),
        ('task_response_wall_s', 'upload -> command (planning included), wall'),
    ):
        values = [s[key] for s in summaries if s.get(key) is not None]
        p50, p99 = _stat(values, 50), _stat(values, 99)
        met = p50 <= TARGET_P50_S and p99 <= TARGET_P99_S
        lines.append(
            f'- {label}: p50 {_ms(p50)} ms, p99 {_ms(p99)} ms over {len(values)}: '
            f'{"met" if met else "MISSED"} (targets p50 <= 30 ms, p99 <= 100 ms)'
        )
    return '\n'.join(lines)


def run(
    quick: bool = False, tasks: int = 10, factor: float = 1.0, keep: Path | None = None
) -> str:
    """Bring up, run the chain, report (logs kept in `keep` when given)."""
    chain = task_chain(2 if quick else tasks)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix='hrm_bench_response_') as folder:
        work = keep or Path(folder)
        work.mkdir(parents=True, exist_ok=True)
        summaries = run_chain(chain, 0.0 if quick else factor, work)
    return report(summaries, 0.0 if quick else factor, time.perf_counter() - started)


def main(argv: list[str]) -> None:
    """Command line entry: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='two tasks, unpaced (tests)')
    parser.add_argument('--tasks', type=int, default=10)
    parser.add_argument(
        '--factor', type=float, default=1.0, help='real-time factor of the clock (0: unpaced)'
    )
    parser.add_argument(
        '--keep',
        type=Path,
        default=None,
        help='keep the tasks, console logs and node logs in this folder',
    )
    args = parser.parse_args(argv)
    print(run(args.quick, args.tasks, args.factor, args.keep))


if __name__ == '__main__':
    main(sys.argv[1:])
