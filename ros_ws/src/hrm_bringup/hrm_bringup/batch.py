"""Many scenarios through the whole node graph, N graphs at once (`make batch N=4`,
`ros2 run hrm_bringup batch --jobs N [--tasks M] [SCENARIO ...]`).

Each task is one demo run (`python -m hrm_bringup.demo`: bring-up of every node as its own
process, the console running the scenario, the bag, the independent check), in its own
ROS_DOMAIN_ID (hrm_bringup.domains: held by a lock file for the run), so concurrent graphs
never see each other. At most `--jobs` tasks run at a time, by the standard library's thread
pool; nothing else is scheduled here, so on a cluster the same task is one pod of a Job (see
the README). A task's cost is measured whole, from the kernel's accounting of the demo process
and every process below it (wait4): CPU seconds of bring-up, planning, run and teardown.

Writes `<out>/batch.json` (one record per task and the totals) and prints a table; the exit
code is 0 when every task ran (a scenario that the rig refuses, such as an infeasible target,
is a task that ran: its outcome says so), 1 when a task could not run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from hrm_bringup.bringup import real_time_factor
from hrm_bringup.domains import claim_domain_id

TASK_TIMEOUT_S = 900.0


@dataclass(frozen=True)
class TaskResult:
    """One task's outcome and whole cost."""

    index: int
    scenario: str
    domain_id: int
    ran: bool  # the demo wrote its summary
    success: bool  # console SUCCEEDED and the independent checker ok
    outcome: str  # final console state, or why the task did not run
    task_sim_s: float
    wall_s: float
    cpu_s: float  # every process of the task: bring-up, planning, run, teardown


def task_list(scenarios: Sequence[Path], tasks: int) -> list[Path]:
    """`tasks` scenarios, cycling through the given ones in order."""
    if not scenarios:
        raise ValueError('no scenario to run')
    if tasks < 1:
        raise ValueError(f'tasks {tasks}: expected at least 1')
    return [scenarios[i % len(scenarios)] for i in range(tasks)]


def throughput(results: Sequence[TaskResult], wall_s: float) -> dict[str, float]:
    """Tasks per hour and the mean whole cost of a task."""
    done = [r for r in results if r.ran]
    return {
        'tasks': len(results),
        'tasks_ran': len(done),
        'tasks_succeeded': sum(r.success for r in done),
        'wall_s': wall_s,
        'tasks_per_hour': 3600.0 * len(done) / wall_s if wall_s > 0 else 0.0,
        'mean_task_wall_s': sum(r.wall_s for r in done) / len(done) if done else 0.0,
        'mean_task_cpu_s': sum(r.cpu_s for r in done) / len(done) if done else 0.0,
        'mean_task_sim_s': sum(r.task_sim_s for r in done) / len(done) if done else 0.0,
    }


def run_task(index: int, scenario: Path, out_dir: Path, real_time_factor: str) -> TaskResult:
    """One demo run in a domain of its own; its whole CPU from wait4."""
    domain_id, lock = claim_domain_id()
    task_dir = out_dir / f'task_{index:03d}'
    environment = {**os.environ, 'ROS_DOMAIN_ID': str(domain_id)}
    started = time.perf_counter()
    try:
        with open(task_dir.with_suffix('.log'), 'w') as log:
            process = subprocess.Popen(
                [
                    sys.executable,
                    '-m',
                    'hrm_bringup.demo',
                    '--out',
                    str(task_dir),
                    '--scenario',
                    str(scenario),
                    '--real-time-factor',
                    real_time_factor,
                    '--timeout',
                    f'{TASK_TIMEOUT_S:g}',
                ],
                env=environment,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            _, status, usage = os.wait4(process.pid, 0)
            process.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    finally:
        lock.close()
    wall_s = time.perf_counter() - started
    cpu_s = usage.ru_utime + usage.ru_stime
    summary_path = task_dir / 'summary.json'
    if not summary_path.is_file():
        return TaskResult(
            index,
            scenario.stem,
            domain_id,
            False,
            False,
            f'no summary (see {task_dir.with_suffix(".log")})',
            0.0,
            wall_s,
            cpu_s,
        )
    summary = json.loads(summary_path.read_text())
    outcome = (
        str(summary['refused'])
        if summary.get('refused')
        else str(summary['console'].get('final_state'))
    )
    return TaskResult(
        index,
        scenario.stem,
        domain_id,
        True,
        bool(summary['success']),
        outcome,
        float(summary.get('task_duration_sim_s') or 0.0),
        wall_s,
        cpu_s,
    )


def run_batch(
    scenarios: Sequence[Path], tasks: int, jobs: int, out_dir: Path, real_time_factor: str = 'max'
) -> dict[str, Any]:
    """Every task, at most `jobs` at a time; the records and totals (also in batch.json)."""
    if jobs < 1:
        raise ValueError(f'jobs {jobs}: expected at least 1')
    planned = task_list(scenarios, tasks)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        results = list(
            pool.map(
                lambda item: run_task(item[0], item[1], out_dir, real_time_factor),
                enumerate(planned),
            )
        )
    report = {
        'jobs': jobs,
        'real_time_factor': real_time_factor,
        'totals': throughput(results, time.perf_counter() - started),
        'tasks': [asdict(r) for r in results],
    }
    (out_dir / 'batch.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def table(report: dict[str, Any]) -> str:
    """The batch as markdown: one row per task, then the totals."""
    lines = [
        '| task | scenario | domain | success | outcome | task [s sim] | wall [s] | CPU [s] |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for t in report['tasks']:
        lines.append(
            f'| {t["index"]} | {t["scenario"]} | {t["domain_id"]} | {t["success"]} | '
            f'{t["outcome"]} | {t["task_sim_s"]:.1f} | {t["wall_s"]:.1f} | '
            f'{t["cpu_s"]:.1f} |'
        )
    totals = report['totals']
    lines += [
        '',
        f'{totals["tasks_ran"]}/{totals["tasks"]} tasks ran, '
        f'{totals["tasks_succeeded"]} succeeded, {report["jobs"]} at a time: '
        f'{totals["wall_s"]:.1f} s wall, **{totals["tasks_per_hour"]:.1f} tasks/hour**; '
        f'per task {totals["mean_task_wall_s"]:.1f} s wall, '
        f'{totals["mean_task_cpu_s"]:.1f} CPU-s (whole: bring-up, planning, run)',
    ]
    return '\n'.join(lines)


def _factor_text(text: str) -> str:
    """The demo's --real-time-factor, checked here so a typo fails before any graph starts."""
    return 'max' if real_time_factor(text) == 0.0 else text


def default_scenarios() -> list[Path]:
    """The shipped scenarios (scenarios/*.yaml under the project root)."""
    root = Path(os.environ.get('HRM_ROOT', Path.cwd()))
    return sorted((root / 'scenarios').glob('*.yaml'))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_bringup batch` and `make batch`."""
    parser = argparse.ArgumentParser(prog='batch', description=__doc__.split('\n\n')[0])
    parser.add_argument(
        'scenarios',
        nargs='*',
        type=Path,
        help='scenario YAML files (default: every shipped scenario)',
    )
    parser.add_argument('--jobs', type=int, default=2, help='graphs at once (2)')
    parser.add_argument(
        '--tasks',
        type=int,
        default=None,
        help='tasks in all, cycling through the scenarios (one each)',
    )
    parser.add_argument('--out', type=Path, default=Path('outputs/batch'))
    parser.add_argument(
        '--real-time-factor',
        default='max',
        type=_factor_text,
        help="each graph's pace: 'max' (unpaced, default) or a number",
    )
    args = parser.parse_args(argv)
    scenarios = args.scenarios or default_scenarios()
    missing = [str(s) for s in scenarios if not s.is_file()]
    if missing:
        print(f'batch: no such scenario: {", ".join(missing)}', file=sys.stderr)
        return 2
    try:
        report = run_batch(
            scenarios, args.tasks or len(scenarios), args.jobs, args.out, args.real_time_factor
        )
    except ValueError as error:
        print(f'batch: {error}', file=sys.stderr)
        return 2
    print(table(report))
    print(f'batch: records in {args.out / "batch.json"}, one folder per task', flush=True)
    return 0 if report['totals']['tasks_ran'] == report['totals']['tasks'] else 1


if __name__ == '__main__':
    sys.exit(main())
