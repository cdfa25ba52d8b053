"""The hrm_joint_sim cores never import rclpy."""

import subprocess
import sys

import pytest

CORES = [
    'servo',
    'joint_rt_application',
    'bus_schedule',
    'central_controller',
    'parameters',
]


@pytest.mark.parametrize('module', CORES)
def test_core_module_does_not_import_rclpy(module):
    """Importing the core module in a fresh interpreter leaves rclpy unloaded."""
    code = f'import hrm_joint_sim.{module}, sys; assert "rclpy" not in sys.modules'
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 0
