"""Checks that the protocol core modules never import rclpy (or any ROS message package)."""

import os
import subprocess
import sys

PURE_MODULES = (
    'errors',
    'mil1553',
    'mil1553.words',
    'mil1553.transfers',
    'mil1553.timing',
    'mil1553.remote_terminal',
    'mil1553.bus_controller',
    'carrier',
    'protocol',
    'protocol.fields',
    'protocol.states',
    'protocol.joint_codec',
    'protocol.buses',
    'protocol.joint_bus',
    'protocol.ground_bus',
    'protocol.udp',
    'udp_link',
    'topics',
    'bus_monitor',
    'lockstep',
    'link_faults',
    'start_arguments',
)


def test_pure_modules_do_not_import_rclpy():
    """Importing every core module in a fresh interpreter loads neither rclpy nor std_msgs."""
    imports = '; '.join(f'import hrm_msgs_py.{name}' for name in PURE_MODULES)
    code = (
        f'{imports}; import sys; bad = [m for m in sys.modules '
        f"if m.split('.')[0] in ('rclpy', 'std_msgs', 'rosidl_runtime_py')]; "
        f'assert not bad, bad'
    )
    result = subprocess.run(
        [sys.executable, '-c', code],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
