"""The core modules (relay, recorder, canonical CDR, bag comparison, definitions,
errors) never import rclpy."""

import os
import subprocess
import sys

import pytest

CORE = [
    'errors',
    'relay',
    'msg_definitions',
    'recorder',
    'cdr_canonical',
    'bag_compare',
]


@pytest.mark.parametrize('module', CORE)
def test_core_module_does_not_import_rclpy(module):
    """Importing the module in a fresh interpreter leaves rclpy unloaded."""
    code = (
        f'import sys, hrm_ground_inspection.{module}; '
        "assert 'rclpy' not in sys.modules, 'rclpy imported'"
    )
    result = subprocess.run(
        [sys.executable, '-c', code],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
