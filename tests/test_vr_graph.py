"""The VR through the node graph: a short task near the paper's target with the end camera and
the overlay running; the camera's rate, the overlay frames and the mark error at the end,
checked against an independent projection of the arm's measured state."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from sensor_msgs.msg import JointState

from hrm_bringup.bringup import RunningGraph
from hrm_bringup.demo import _console_command, run_console
from hrm_bringup.graph import GraphOptions
from hrm_bringup.vr_capture import VrCapture
from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.topics import JOINT_STATES_TOPIC
from hrm_planner.scenario import parse_scenario
from hrm_vr.camera import CameraRig
from hrm_vr.scene import mark_points_world

BENCH_DIR = Path(__file__).resolve().parents[1] / 'bench'


def _near_target_task() -> dict:
    sys.path.insert(0, str(BENCH_DIR))
    import bench_fig5

    return bench_fig5.verification_chain(1)[0]


def _mark_error_px(scenario, q_rad: np.ndarray) -> float:
    """Largest distance between the marks seen from q and from the target state, projected
    by hand with the camera's stated intrinsics (not through hrm_vr.camera)."""
    rig = CameraRig(scenario.robot)
    marks = mark_points_world(scenario, rig)
    fx = 320.0 / math.tan(math.radians(16.0))
    pixels = []
    for q in (q_rad, scenario.q_target_rad):
        T = np.linalg.inv(rig.camera_pose(q))
        cam = marks @ T[:3, :3].T + T[:3, 3]
        pixels.append(
            np.column_stack(
                (319.5 + fx * cam[:, 0] / cam[:, 2], 239.5 + fx * cam[:, 1] / cam[:, 2])
            )
        )
    return float(np.max(np.linalg.norm(pixels[0] - pixels[1], axis=1)))


@pytest.mark.timeout(300)
def test_camera_rate_overlays_and_the_final_mark_error(tmp_path: Path) -> None:
    data = _near_target_task()
    scenario = parse_scenario(data)
    path = tmp_path / 'task.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    options = GraphOptions(
        real_time_factor=0.0,
        monitor=False,
        vr=True,
        extra_participants=('operator_console',),
        initial_positions_rad=tuple(scenario.q_initial_rad),
    )
    states: dict[int, np.ndarray] = {}
    with RunningGraph(options, tmp_path / 'logs', startup_timeout_s=120.0) as graph:
        assert graph.start() is None
        node = graph.watcher.node
        joint_states = node.create_subscription(
            JointState,
            JOINT_STATES_TOPIC,
            lambda msg: states.__setitem__(
                round(header_stamp_s(msg) * 1000), np.array(msg.position)
            ),
            topic_qos(JOINT_STATES_TOPIC),
        )
        capture = VrCapture(node)
        graph.watcher.spin_in_background()
        assert graph.watcher.wait_until_matched([joint_states, *capture.subscriptions], 30.0)
        summary_path = tmp_path / 'summary.json'
        code = run_console(graph, _console_command(path, summary_path, 120.0), 120.0)
        assert code == 0, (tmp_path / 'logs').iterdir()
        vr = capture.finish(0.0, tmp_path)
        graph.watcher.stop_spinning()
    assert vr.camera_image_rate_hz == pytest.approx(10.0, abs=0.05)
    assert vr.overlay_frames == vr.camera_frames  # one overlay per camera image
    assert set(vr.pngs) == {'start', 'mid', 'end'}
    assert all((tmp_path / f'overlay_{label}.png').is_file() for label in vr.pngs)
    assert vr.overlay_pixel_error_final_px is not None and vr.last_frame_stamp_s is not None
    q_last = states[round(vr.last_frame_stamp_s * 1000)]
    # The published error is what the image shows: the independent projection of the state the
    # last frame was filmed from, to the detector's accuracy; it shrank as the arm converged.
    assert vr.overlay_pixel_error_final_px == pytest.approx(
        _mark_error_px(scenario, q_last), abs=0.2
    )
    assert vr.overlay_pixel_error_final_px < vr.overlay_pixel_error_first_px
