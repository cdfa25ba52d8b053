"""`hrm-check RESULT.json [--scenario SCENARIO.yaml]`: the independent checker on a result file.

Recomputes what the result claims from its trajectory (trajectory_check): against the original
scenario file when given (and then its `scenario_resolved` must agree with it), else against the
result's own `scenario_resolved`. Prints the report; exit 0 when ok, 1 when not, 2 when the
input cannot be read.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from hrm_planner.checker_scenario import ScenarioReadError
from hrm_planner.trajectory_check import CheckReport, check_result, check_trajectory


def _text(name: str, report: CheckReport) -> str:
    clearance = (
        'no obstacle'
        if math.isinf(report.min_clearance_m)
        else f'{1000 * report.min_clearance_m:.2f} mm'
    )
    lines = [
        f'{name}: ok={report.ok} collision={report.collision} min clearance {clearance}, '
        f'final error {1000 * report.final_position_error_m:.2f} mm, max joint speed '
        f'{math.degrees(report.max_joint_speed_rad_s):.4f} deg/s, duration '
        f'{report.duration_s:.2f} s, {report.samples} samples, {report.checks} checks'
    ]
    lines += [f'  violation: {v}' for v in report.violations]
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of `hrm-check`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('result', type=Path, help='result JSON (SCENARIO_FORMAT.md)')
    parser.add_argument(
        '--scenario', type=Path, default=None, help='the scenario YAML the result was planned from'
    )
    args = parser.parse_args(argv)
    try:
        result = json.loads(args.result.read_text(encoding='utf-8'))
        if args.scenario is not None:
            report = check_result(result, args.scenario)
        elif isinstance(result.get('scenario_resolved'), dict):
            report = check_trajectory(
                result['scenario_resolved'], result.get('t_s', []), result.get('q_rad', [])
            )
        else:
            print(
                f'hrm-check: {args.result} has no scenario_resolved: give --scenario',
                file=sys.stderr,
            )
            return 2
    except (
        OSError,
        UnicodeDecodeError,
        json.JSONDecodeError,
        ScenarioReadError,
        AttributeError,
    ) as error:
        print(f'hrm-check: cannot read the input: {error}', file=sys.stderr)
        return 2
    try:
        print(_text(str(result.get('scenario', args.result.stem)), report), flush=True)
    except BrokenPipeError:  # `hrm-check ... | head -1`: the verdict is the exit code
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0 if report.ok else 1


if __name__ == '__main__':
    sys.exit(main())
