"""The paper's Fig. 5: response time of a tracking-planning instruction, VR method against the
traditional machine-vision method, over repeated verifications through the node graph.

Run: `source env.sh && python bench/bench_fig5.py [--quick] [--verifications N] [--factor F]
[--plot docs/fig5.png]`

Each verification is one instruction: the console uploads a task whose target state puts the
tool at a new placement of the replaceable module near the paper's target (joints 3-5 within
0.6 deg of the paper's target and 0.3 deg inside their limits, seeded), starts it when READY
and waits for the end; the next verification starts where the arm stopped. The same chain runs
twice, each in its own graph (lockstep, paced at real-time factor F, 1 by default, with the end
camera):
- VR: the notebook takes the target state from the virtual model (the uploaded task);
- vision: the notebook waits for the first end-camera frame after the upload, the vision node
  detects the four mark points (OpenCV), solves the module's pose by PnP (IPPE) and the target
  state by IK, and the notebook plans to that estimate.
Response = the task's upload -> the first TRACK joint command on the joint bus (the console's
passive probe), in simulated and in wall time; planning is included in both methods. End error =
the tool's distance from where the module must be grabbed (the true target), from the arm's last
measured state.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from bench_common import REPO_DIR, SCENARIO_DIR, console_task, markdown_table
from sensor_msgs.msg import JointState

from hrm_bringup.bringup import RunningGraph
from hrm_bringup.graph import GraphOptions
from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.topics import JOINT_STATES_TOPIC
from hrm_planner.scenario import parse_scenario
from hrm_planner.task_view import TaskView
from hrm_vr.camera import CameraRig
from hrm_vr.end_camera import EndCamera
from hrm_vr.marks import detect_marks

SEED = 20261221
SPREAD_DEG = 0.6  # each target: the paper's, joints 3-5 moved up to this much (uniform)
LIMIT_MARGIN_DEG = 0.3
METHODS = (('VR', 'scenario'), ('vision', 'vision'))
DEFAULT_PLOT = REPO_DIR / 'docs' / 'fig5.png'


def verification_chain(count: int, seed: int = SEED) -> list[dict[str, Any]]:
    """Scenario mappings near the paper's target, each starting at the previous target, each
    with all four mark points seen whole from its start (else the vision method cannot work:
    a target drawn so that they are not is drawn again)."""
    base = yaml.safe_load((SCENARIO_DIR / 'paper_fig4.yaml').read_text())
    rng = np.random.default_rng(seed)
    camera = EndCamera(0.1)
    paper = [float(v) for v in base['q_target_deg']]
    limits = {int(j): v for j, v in base['joint_limits_deg'].items()}
    q = list(paper)
    q[2:5] = [v - 0.4 if j == 3 else v + 0.4 for j, v in zip((3, 4, 5), q[2:5], strict=True)]
    chain = []
    while len(chain) < count:
        target = list(q)
        for joint in (3, 4, 5):
            low, high = limits[joint]
            target[joint - 1] = float(
                np.clip(
                    paper[joint - 1] + rng.uniform(-SPREAD_DEG, SPREAD_DEG),
                    low + LIMIT_MARGIN_DEG,
                    high - LIMIT_MARGIN_DEG,
                )
            )
        data = {
            **base,
            'name': f'fig5_{len(chain) + 1}',
            'obstacles': base['obstacles'],
            'q_initial_deg': [round(v, 4) for v in q],
            'q_target_deg': [round(v, 4) for v in target],
            'time_limit_s': 60,
        }
        scenario = parse_scenario(data)
        camera.set_task(TaskView(0, scenario, 0.0))
        if not detect_marks(camera.film(scenario.q_initial_rad, 0.0).rgb).all_found:
            continue
        chain.append(data)
        q = data['q_target_deg']
    return chain


class LastJointState:
    """The last measured joint state, from /joint_states on the bring-up's watcher node."""

    def __init__(self, graph: RunningGraph) -> None:
        assert graph.watcher is not None
        self._lock = threading.Lock()
        self._q_rad: np.ndarray | None = None
        self._watcher = graph.watcher
        graph.watcher.node.create_subscription(
            JointState, JOINT_STATES_TOPIC, self._on_state, topic_qos(JOINT_STATES_TOPIC)
        )
        graph.watcher.spin_in_background()

    def _on_state(self, msg: JointState) -> None:
        with self._lock:
            self._q_rad = np.array(msg.position, dtype=float)

    def settled(self, wall_s: float = 0.5) -> np.ndarray:
        """The state once it has stopped changing for `wall_s` (the clock is paused)."""
        last, same_since = None, time.monotonic()
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            with self._lock:
                q = None if self._q_rad is None else self._q_rad.copy()
            if q is not None and last is not None and np.array_equal(q, last):
                if time.monotonic() - same_since >= wall_s:
                    return q
            else:
                last, same_since = q, time.monotonic()
            time.sleep(0.05)
        raise RuntimeError('no settled joint state within 30 s')

    def stop(self) -> None:
        self._watcher.stop_spinning()


def run_method(
    chain: list[dict[str, Any]], target_source: str, factor: float, folder: Path
) -> list[dict[str, Any]]:
    """Every verification through one graph: the console's summary of each, with the end error
    against the true target."""
    folder.mkdir(parents=True, exist_ok=True)
    first = chain[0]['q_initial_deg']
    options = GraphOptions(
        real_time_factor=factor,
        monitor=False,
        vr=True,
        target_source=target_source,
        extra_participants=('operator_console',),
        initial_positions_rad=tuple(math.radians(v) for v in first),
    )
    rig = CameraRig(parse_scenario(chain[0]).robot)
    results: list[dict[str, Any]] = []
    with RunningGraph(options, folder / 'logs', startup_timeout_s=120.0) as graph:
        died = graph.start()
        if died is not None:
            raise RuntimeError(f'{died.describe()} at start-up')
        last_state = LastJointState(graph)
        q_start_deg = list(first)
        for index, data in enumerate(chain):
            data = {**data, 'q_initial_deg': q_start_deg}  # where the arm really is
            result = console_task(folder, index + 1, data, 120.0)
            q_end = last_state.settled()
            truth = parse_scenario(data).q_target_rad
            result['true_end_error_m'] = float(
                np.linalg.norm(rig.tool_pose(q_end)[:3, 3] - rig.tool_pose(truth)[:3, 3])
            )
            results.append(result)
            q_start_deg = [round(math.degrees(v), 6) for v in q_end]
            for joint, value_deg in data['locked_joints_deg'].items():  # as locked, not as
                q_start_deg[int(joint) - 1] = value_deg  # the encoders quantize them
        last_state.stop()
    return results


def _ms(value: float | None) -> str:
    return '-' if value is None or not math.isfinite(value) else f'{1000 * value:.1f}'


def _series(results: list[dict[str, Any]], key: str) -> list[float]:
    return [r[key] for r in results if r.get(key) is not None]


def plot(runs: dict[str, list[dict[str, Any]]], path: Path) -> None:
    """Response time over the verifications, both methods, simulated and wall time."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    for axis, key, title in (
        (axes[0], 'task_response_sim_s', 'simulated time'),
        (axes[1], 'task_response_wall_s', 'wall time'),
    ):
        for (label, results), marker in zip(runs.items(), ('o', 's'), strict=True):
            values = [1000 * r[key] if r.get(key) is not None else np.nan for r in results]
            axis.plot(range(1, len(values) + 1), values, marker=marker, label=label)
            if any(np.isfinite(values)):
                axis.axhline(np.nanmedian(values), linestyle=':', color=axis.lines[-1].get_color())
        axis.set_title(f'upload -> first joint command ({title})')
        axis.set_xlabel('verification')
        axis.set_ylabel('response time [ms]')
        axis.grid(True, alpha=0.3)
        axis.legend()
    fig.suptitle('Fig. 5 reproduced: VR method vs machine vision (dotted: medians)')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(runs: dict[str, list[dict[str, Any]]], factor: float, wall_s: float) -> str:
    """The percentiles of both methods, and what the comparison shows, as markdown."""
    rows = []
    for label, results in runs.items():
        succeeded = sum(r.get('final_state') == 'SUCCEEDED' for r in results)
        row: list[object] = [label, f'{succeeded}/{len(results)}']
        for key in ('task_response_sim_s', 'task_response_wall_s'):
            values = _series(results, key)
            row += [
                _ms(float(np.percentile(values, 50)) if values else None),
                _ms(float(np.percentile(values, 99)) if values else None),
            ]
        errors = _series(results, 'true_end_error_m')
        row += [
            f'{1000 * float(np.median(errors)):.2f}' if errors else '-',
            f'{1000 * max(errors):.2f}' if errors else '-',
        ]
        rows.append(row)
    count = max(len(r) for r in runs.values())
    return '\n'.join(
        [
            '### Fig. 5: response time, VR method vs machine vision',
            '',
            f'{count} verifications per method, each method in its own graph (lockstep, real-time '
            f'factor {factor:g}, end camera at 10 Hz sim), {wall_s:.0f} s wall in all. Response = '
            'the upload of the instruction -> the first TRACK joint command on the joint bus.',
            '',
            markdown_table(
                (
                    'method',
                    'succeeded',
                    'p50 [ms sim]',
                    'p99 [ms sim]',
                    'p50 [ms wall]',
                    'p99 [ms wall]',
                    'end error p50 [mm]',
                    'end error max [mm]',
                ),
                rows,
            ),
            '',
            'What it shows: with the target state from the virtual model the notebook plans at '
            'once; the vision method first waits for the next camera frame (up to one frame '
            'period in simulated time), then detects the marks, solves PnP and IK (a few ms of '
            'wall time); its target carries the PnP error (a fraction of a millimetre at the '
            "grasp point here), below the planner's own stopping tolerance, so both end about "
            "as close. What it does not show: a real camera's noise, blur, exposure and "
            'lighting (the emulated image is noise-free, so detection is easy and accurate), '
            "nor the paper's own machine-vision pipeline, which the paper does not describe. "
            'Wall-time outliers of a second or more occur in both methods (not diagnosed; the '
            'simulated times show none).',
        ]
    )


def run(
    quick: bool = False,
    verifications: int = 20,
    factor: float = 1.0,
    plot_path: Path | None = None,
    keep: Path | None = None,
) -> str:
    """Both methods over the same chain; the table (and the plot when asked)."""
    chain = verification_chain(2 if quick else verifications)
    started = time.perf_counter()
    runs: dict[str, list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory(prefix='hrm_bench_fig5_') as folder:
        work = keep or Path(folder)
        for label, source in METHODS:
            runs[label] = run_method(chain, source, 0.0 if quick else factor, work / source)
    if plot_path is not None:
        plot(runs, plot_path)
    return report(runs, 0.0 if quick else factor, time.perf_counter() - started)


def main(argv: list[str]) -> None:
    """Command line entry: print the table, write the plot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='two verifications, unpaced')
    parser.add_argument('--verifications', type=int, default=20)
    parser.add_argument(
        '--factor', type=float, default=1.0, help='real-time factor of the clock (0: unpaced)'
    )
    parser.add_argument(
        '--plot', default=str(DEFAULT_PLOT), help='where to write the figure (empty: no figure)'
    )
    parser.add_argument(
        '--keep',
        type=Path,
        default=None,
        help='keep the tasks, console logs and node logs in this folder',
    )
    args = parser.parse_args(argv)
    print(
        run(
            args.quick,
            args.verifications,
            args.factor,
            Path(args.plot) if args.plot else None,
            args.keep,
        )
    )


if __name__ == '__main__':
    main(sys.argv[1:])
