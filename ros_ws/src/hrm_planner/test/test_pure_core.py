"""The planning core imports numpy, Pinocchio and coal, never rclpy."""

import subprocess
import sys

CORE = [
    'robot',
    'errors',
    'geometry_errors',
    'kinematics',
    'urdf',
    'scenario',
    'obstacles',
    'distance_index',
    'escape_ik',
    'reference',
    'path_timing',
    'joint_space_search',
    'planner',
    'runner',
    'cli',
    'trajectory_check',
    'plotting',
    'trajectory_csv',
]


def test_core_modules_do_not_load_rclpy() -> None:
    """Importing every core module in a fresh interpreter leaves rclpy unloaded."""
    code = (
        'import sys\n'
        + ''.join(f'import hrm_planner.{m}\n' for m in CORE)
        + "assert 'rclpy' not in sys.modules, 'rclpy was imported'\n"
    )
    run = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=60, check=False
    )
    assert run.returncode == 0, run.stderr
