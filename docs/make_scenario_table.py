"""Regenerate the README's table of shipped scenario results and the Fig. 4 plot.

Run: `source env.sh && python docs/make_scenario_table.py` (about a minute). Every number comes
from the independent checker (hrm_planner.trajectory_check.check_result: its own reading of the
scenario file, which the result's scenario_resolved must agree with) applied to the trajectory;
response and planning are the result's process CPU (to the first command, and the whole plan).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.plotting import plot_fig4
from hrm_planner.runner import run_scenario
from hrm_planner.scenario import load_scenario
from hrm_planner.trajectory_check import check_result

ROOT = Path(__file__).resolve().parents[1]


def _row(path: Path, config: PlannerConfig) -> str:
    scenario = load_scenario(path)
    record = run_scenario(scenario, config)
    result = record.to_result()
    if record.reason.startswith('refused:'):
        return f'| {scenario.name} | refused | - | - | - | - | - | - | {record.reason} |'
    report = check_result(result, path)
    ratio = record.t_s[-1] / record.lower_bound_s if record.lower_bound_s > 0 else math.nan
    clearance_m = report.min_clearance_m
    clearance = f'{clearance_m:.3f}' if math.isfinite(clearance_m) else '-'
    if scenario.name == 'paper_fig4' and config.avoid_obstacles:
        plot_fig4(
            record.t_s,
            record.q_rad,
            list(scenario.moving_joints),
            record.min_clearance_m,
            scenario.safety_threshold_m,
            'paper_fig4 (hrm-plan)',
            ROOT / 'docs' / 'fig4.png',
            max_joint_speed_rad_s=scenario.max_joint_speed_rad_s,
        )
    verdict = 'yes' if report.ok else f'no: {report.violations[0].split(";")[0]}'
    return (
        f'| {scenario.name} | {verdict} | '
        f'{record.t_s[-1]:.1f} | {ratio:.3f} | {clearance} | '
        f'{1000 * report.final_position_error_m:.2f} | {1000 * result["response_s"]:.0f} | '
        f'{result["planning_s"]:.2f} | {record.reason} |'
    )


def main() -> int:
    header = (
        '| scenario | success by the checker | duration [s] | / lower bound '
        '| min clearance [m] '
        '| final error [mm] | response [ms] | planning [s] | reason |\n'
        '|---|---|---|---|---|---|---|---|---|'
    )
    for label, config in (
        ('escape-velocity planner', PlannerConfig()),
        ('plain tracker, no avoidance', PlannerConfig(avoid_obstacles=False)),
    ):
        print(f'\n{label}:\n\n{header}')
        for path in sorted((ROOT / 'scenarios').glob('*.yaml')):
            print(_row(path, config))
    return 0


if __name__ == '__main__':
    sys.exit(main())
