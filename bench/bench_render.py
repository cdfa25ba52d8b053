"""What does a frame of the end camera and of the VR overlay cost? (the VR's frame budget)

Run: `source env.sh && python bench/bench_render.py [--quick] [--frames N]`

The paper task (paper_fig4) is filmed along the straight joint-space motion from q_initial to
q_target (N frames, evenly spaced in the path parameter s; the obstacle does not move), and N
times at the target state, where the target module fills the view. Each frame is split into:
- scene assembly: FK of the arm and the primitives (`scene.world_primitives`, module pose
  included, as the end camera calls it);
- ray cast: `Renderer.render` (640 x 480 rgb and depth);
- wireframe: the virtual model at the target state projected (`overlay.wireframe_segments`),
  and drawing it with the virtual and seen marks (`overlay.draw_overlay`);
- vision baseline: mark detection (`marks.detect_marks`), then, on frames where at least 4
  marks are found, PnP (`marks.solve_module_pose`) and the target state back from the pose
  (`vision_target.target_state_from_module`, seeded with the frame's state).
Every stage is timed in wall time on every frame; the table gives p50 / p99 / max in ms. The
motion also says from where on the module is in view and the marks are found.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from bench_common import SCENARIO_DIR, machine_lines, markdown_table, stats_us

from hrm_planner.scenario import Scenario, load_scenario
from hrm_vr.camera import CameraRig
from hrm_vr.marks import MarkPoseError, detect_marks, solve_module_pose
from hrm_vr.overlay import draw_overlay, wireframe_segments
from hrm_vr.render import Renderer
from hrm_vr.scene import mark_points_world, module_pose, world_primitives
from hrm_vr.vision_target import (
    TargetStateError,
    module_pose_from_camera,
    target_state_from_module,
)

STAGES = (
    'scene assembly',
    'ray cast',
    'wireframe projection',
    'overlay drawing',
    'mark detection',
    'PnP',
    'target state (IK)',
)
FRAME_STAGES = ('scene assembly', 'ray cast')  # what the end camera pays per frame
OVERLAY_STAGES = ('wireframe projection', 'overlay drawing', 'mark detection')
FRAME_TARGET_MS = 20.0  # the VR's budget for a rendered frame


def _timed(costs: dict[str, list[float]], stage: str, fn: Callable[[], Any]) -> Any:
    """fn(), its wall time appended to costs[stage] and its thread CPU time to the CPU entry."""
    started_cpu = time.thread_time()
    started = time.perf_counter()
    out = fn()
    costs[stage].append(time.perf_counter() - started)
    costs[f'{stage} CPU'].append(time.thread_time() - started_cpu)
    return out


def film(
    scenario: Scenario, states: np.ndarray, t_s: np.ndarray
) -> tuple[dict[str, list[float]], list[dict[str, Any]]]:
    """Every stage of every frame timed; per frame what was seen."""
    rig = CameraRig(scenario.robot)
    renderer = Renderer(rig.camera)
    q_target = scenario.q_target_rad
    T_target = rig.camera_pose(q_target)
    virtual_marks_px, _ = rig.camera.world_to_pixels(T_target, mark_points_world(scenario, rig))
    n_marks = len(scenario.target_object.mark_points_m)
    costs: dict[str, list[float]] = {}
    for stage in STAGES:
        costs[stage], costs[f'{stage} CPU'] = [], []
    gc.collect()
    frames = []
    for q, t in zip(states, t_s, strict=True):
        primitives = _timed(
            costs, 'scene assembly', lambda q=q, t=t: world_primitives(scenario, q, float(t), rig)
        )
        layers = renderer.render_layers(primitives, rig.camera_pose(q))  # warm, for the facts
        rgb, _ = _timed(
            costs, 'ray cast', lambda q=q, p=primitives: renderer.render(p, rig.camera_pose(q))
        )
        virtual = world_primitives(scenario, q_target, float(t), rig)
        segments = _timed(
            costs,
            'wireframe projection',
            lambda v=virtual: wireframe_segments(v, rig.camera, T_target),
        )
        detection = _timed(costs, 'mark detection', lambda rgb=rgb: detect_marks(rgb, n_marks))
        _timed(
            costs,
            'overlay drawing',
            lambda rgb=rgb, s=segments, d=detection: draw_overlay(
                rgb, s, virtual_marks_px, d.centroids_px
            ),
        )
        module_index = next(i for i, p in enumerate(primitives) if p.name == 'module')
        frame: dict[str, Any] = {
            'module_px': int(np.count_nonzero(layers.primitive_index == module_index)),
            'marks_found': int(detection.found.sum()),
            'ik_error_rad': None,
        }
        if detection.found.sum() >= 4:
            try:
                T_cam_module = _timed(
                    costs,
                    'PnP',
                    lambda d=detection: solve_module_pose(
                        rig.camera, d.centroids_px, scenario.target_object
                    ),
                )
                T_world_module = module_pose_from_camera(rig, q, T_cam_module)
                result = _timed(
                    costs,
                    'target state (IK)',
                    lambda T=T_world_module, q=q: target_state_from_module(
                        rig, scenario, T, q, strict=False
                    ),
                )
                frame['ik_error_rad'] = float(np.max(np.abs(result.q_rad - q_target)))
            except (MarkPoseError, TargetStateError):
                pass
        frames.append(frame)
    return costs, frames


def _rows(label: str, costs: dict[str, list[float]]) -> list[tuple[object, ...]]:
    rows: list[tuple[object, ...]] = []
    for stage in STAGES:
        if costs[stage]:
            s, cpu = stats_us(costs[stage]), stats_us(costs[f'{stage} CPU'])
            rows.append(
                (
                    label,
                    stage,
                    s['n'],
                    s['p50'] / 1e3,
                    s['p99'] / 1e3,
                    s['max'] / 1e3,
                    cpu['p50'] / 1e3,
                    cpu['p99'] / 1e3,
                )
            )
    for name, stages in (
        ('end camera frame (assembly + ray cast)', FRAME_STAGES),
        ('overlay (projection + drawing + detection)', OVERLAY_STAGES),
    ):
        s = stats_us(np.sum([costs[stage] for stage in stages], axis=0))
        cpu = stats_us(np.sum([costs[f'{stage} CPU'] for stage in stages], axis=0))
        rows.append(
            (
                label,
                f'**{name}**',
                s['n'],
                s['p50'] / 1e3,
                s['p99'] / 1e3,
                s['max'] / 1e3,
                cpu['p50'] / 1e3,
                cpu['p99'] / 1e3,
            )
        )
    return rows


def run(frames: int = 200) -> str:
    """The cost table and the visibility facts as markdown."""
    scenario = load_scenario(SCENARIO_DIR / 'paper_fig4.yaml')
    q_i, q_t = scenario.q_initial_rad, scenario.q_target_rad
    s = np.linspace(0.0, 1.0, frames)
    states = q_i + s[:, None] * (q_t - q_i)
    duration_s = float(np.max(np.abs(q_t - q_i)) / scenario.max_joint_speed_rad_s)
    motion_costs, motion_frames = film(scenario, states, s * duration_s)
    target_costs, target_frames = film(
        scenario, np.repeat(q_t[None, :], frames, axis=0), np.zeros(frames)
    )
    rows = _rows('motion', motion_costs) + _rows('target state', target_costs)
    verdicts = []
    for clock, suffix in (('wall', ''), ('CPU', ' CPU')):
        p99_ms = (
            max(
                stats_us(np.sum([c[st + suffix] for st in FRAME_STAGES], axis=0))['p99']
                for c in (motion_costs, target_costs)
            )
            / 1e3
        )
        verdicts.append(
            f'{clock} {p99_ms:.2f} ms ({"met" if p99_ms <= FRAME_TARGET_MS else "MISSED"})'
        )

    seen = [i for i, f in enumerate(motion_frames) if f['module_px'] > 0]
    found = [
        i
        for i, f in enumerate(motion_frames)
        if f['marks_found'] == len(scenario.target_object.mark_points_m)
    ]
    rig = CameraRig(scenario.robot)
    marks_px, _ = rig.camera.world_to_pixels(
        rig.camera_pose(q_t), mark_points_world(scenario, rig)
    )
    T_module = module_pose(scenario, rig)
    distance_m = float(np.linalg.norm(rig.tool_pose(q_i)[:3, 3] - T_module[:3, 3]))
    ik_errors = [f['ik_error_rad'] for f in target_frames if f['ik_error_rad'] is not None]
    facts = [
        f'- Straight joint-space motion of paper_fig4: {duration_s:.1f} s at '
        f'{np.degrees(scenario.max_joint_speed_rad_s):g} deg/s for the joint that moves most; the '
        f'module '
        f'is {distance_m:.2f} m from the camera at q_initial.',
        '- Module in view from s = '
        + (f'{s[seen[0]]:.3f} (frame {seen[0]} of {frames})' if seen else 'never')
        + '; all marks found from s = '
        + (f'{s[found[0]]:.3f}' if found else 'never')
        + f' ({len(found)} frames with every mark).',
        '- Marks at the target state (px): '
        + ', '.join(f'({u:.2f}, {v:.2f})' for u, v in marks_px)
        + '.',
        f'- Target state back from the rendered image (PnP + IK), worst joint error: '
        f'{max(ik_errors):.2e} rad over {len(ik_errors)} frames.'
        if ik_errors
        else '- Target state back from the image: no frame with 4 marks.',
    ]
    return '\n'.join(
        [
            '### VR frame cost (end camera, overlay, vision baseline)',
            '',
            *machine_lines(),
            '',
            f"{frames} frames of each; times in ms: wall, and the thread's CPU time (leaves out "
            'the time other processes on the shared host ran instead). End camera frame p99, the '
            f'worse of the two sets: {", ".join(verdicts)}; target <= {FRAME_TARGET_MS:g} ms.',
            '',
            markdown_table(
                (
                    'states',
                    'stage',
                    'frames',
                    'p50 ms',
                    'p99 ms',
                    'max ms',
                    'CPU p50 ms',
                    'CPU p99 ms',
                ),
                rows,
            ),
            '',
            *facts,
        ]
    )


def main(argv: list[str]) -> None:
    """Command line entry: print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='20 frames of each (tests)')
    parser.add_argument('--frames', type=int, default=200)
    args = parser.parse_args(argv)
    print(run(20 if args.quick else args.frames))


if __name__ == '__main__':
    main(sys.argv[1:])
