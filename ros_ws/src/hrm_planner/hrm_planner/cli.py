"""`hrm-plan SCENARIO.yaml --out RESULT.json [--plot FIG.png] [--csv TRAJ.csv] [--quiet]`.

Runs a scenario in simulated time (no ROS graph) with the same planner the notebook node runs, and
writes the result JSON of the scenario format, with `scenario_resolved` so it can be checked alone.
A malformed or unsafe scenario gives a refusal result (success false, reason 'refused: ...') and
exit code 2; a run that fails after moving gives exit code 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import yaml

from hrm_planner.errors import ScenarioError
from hrm_planner.runner import ProgressCallback, refusal_result, run_scenario
from hrm_planner.scenario import YAML_LOADER_ERRORS, load_scenario

EXIT_FAILED = 1
EXIT_REFUSED = 2


class ProgressBar:
    """A one-line progress bar on a terminal's stderr, shown once a run has lasted a second and
    redrawn at most ten times a second (each candidate reference is simulated in turn)."""

    def __init__(self, enabled: bool, width: int = 30) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.width = width
        self.started = time.monotonic()
        self.drawn_at = 0.0
        self.shown = False

    def __call__(self, t_s: float, progress: float) -> None:
        now = time.monotonic()
        if not self.enabled or now - self.started < 1.0 or now - self.drawn_at < 0.1:
            return
        self.drawn_at = now
        filled = round(self.width * min(max(progress, 0.0), 1.0))
        bar = '#' * filled + '-' * (self.width - filled)
        sys.stderr.write(f'\r[{bar}] {100 * progress:5.1f}%  t = {t_s:7.2f} s')
        sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write('\n')


def _raw_fields(path: Path) -> tuple[str, list[list[float]]]:
    """Best-effort name and [q_initial] of a scenario that did not parse, for its refusal."""
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, *YAML_LOADER_ERRORS):
        return path.stem, []
    if not isinstance(data, dict):
        return path.stem, []
    q_deg = data.get('q_initial_deg')
    q_rad: list[list[float]] = []
    if (
        isinstance(q_deg, list)
        and len(q_deg) == 7
        and all(
            isinstance(v, (int, float))
            and not isinstance(v, bool)
            and -sys.float_info.max <= v <= sys.float_info.max  # finite, no int overflow
            for v in q_deg
        )
    ):
        q_rad = [[math.radians(v) for v in q_deg]]
    return str(data.get('name', path.stem)), q_rad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='hrm-plan', description=__doc__.splitlines()[0])
    parser.add_argument('scenario', type=Path, help='scenario YAML file')
    parser.add_argument('--out', type=Path, required=True, help='result JSON to write')
    parser.add_argument('--plot', type=Path, help="write the paper's Fig. 4 as a PNG")
    parser.add_argument('--csv', type=Path, help='write the trajectory as CSV')
    parser.add_argument('--quiet', action='store_true', help='no progress bar on stderr')
    args = parser.parse_args(argv)

    try:
        scenario = load_scenario(args.scenario)
    except (ScenarioError, OSError) as exc:
        name, q_initial = _raw_fields(args.scenario)
        result = refusal_result(name, f'refused: malformed scenario: {exc}', q_initial, None)
        args.out.write_text(json.dumps(result, indent=1) + '\n')
        print(f'hrm-plan: {result["reason"]}', file=sys.stderr)
        return EXIT_REFUSED

    bar = ProgressBar(enabled=not args.quiet)
    callback: ProgressCallback = bar
    record = run_scenario(scenario, progress=callback)
    bar.close()
    result = record.to_result()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result) + '\n')
    if args.plot is not None and len(record.t_s) > 1:
        from hrm_planner.plotting import plot_fig4

        plot_fig4(
            record.t_s,
            record.q_rad,
            list(scenario.moving_joints),
            record.min_clearance_m,
            scenario.safety_threshold_m,
            f'{scenario.name}: {record.reason}',
            args.plot,
            max_joint_speed_rad_s=scenario.max_joint_speed_rad_s,
        )
    if args.csv is not None:
        from hrm_planner.trajectory_csv import write_trajectory_csv

        write_trajectory_csv(
            args.csv, record.t_s, record.q_rad, record.qdot_rad_s, record.min_clearance_m
        )
    if record.reason.startswith('refused:'):
        summary = f'{scenario.name}: {record.reason}'
    else:
        clearance = result['min_clearance_m']
        clearance_text = 'none (no obstacles)' if clearance is None else f'{clearance:.4f} m'
        summary = (
            f'{scenario.name}: success={record.success} reason="{record.reason}" '
            f'duration={result["duration_s"]:.2f} s (lower bound {record.lower_bound_s:.2f} s) '
            f'final error={1000 * record.final_position_error_m:.2f} mm '
            f'min clearance={clearance_text}'
        )
    print(summary)
    if record.success:
        return 0
    return EXIT_REFUSED if record.reason.startswith('refused:') else EXIT_FAILED


if __name__ == '__main__':
    sys.exit(main())
