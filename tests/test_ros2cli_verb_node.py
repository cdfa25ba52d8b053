"""Tests of `ros2 node list|info` (hrm_ros2cli.verb_node) against talker.py in another process."""

import importlib.util
from collections.abc import Iterator
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    'ros2cli_harness', Path(__file__).resolve().parent / 'ros2cli_support' / 'harness.py'
)
harness = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(harness)

TALKER_INFO = """/rig/ros2cli_talker
  Subscribers:
    /cmd: std_msgs/msg/String
  Publishers:
    /bytes: std_msgs/msg/UInt8MultiArray
    /chatter: std_msgs/msg/String
    /joint_states: sensor_msgs/msg/JointState
    /latched: std_msgs/msg/String
    /parameter_events: rcl_interfaces/msg/ParameterEvent
    /pose: geometry_msgs/msg/PoseStamped
    /rosout: rcl_interfaces/msg/Log
  Service Servers:
    /rig/ros2cli_talker/describe_parameters: rcl_interfaces/srv/DescribeParameters
    /rig/ros2cli_talker/get_parameter_types: rcl_interfaces/srv/GetParameterTypes
    /rig/ros2cli_talker/get_parameters: rcl_interfaces/srv/GetParameters
    /rig/ros2cli_talker/get_type_description: type_description_interfaces/srv/GetTypeDescription
    /rig/ros2cli_talker/list_parameters: rcl_interfaces/srv/ListParameters
    /rig/ros2cli_talker/set_parameters: rcl_interfaces/srv/SetParameters
    /rig/ros2cli_talker/set_parameters_atomically: rcl_interfaces/srv/SetParametersAtomically
  Service Clients:

  Action Servers:

  Action Clients:

"""


@pytest.fixture(scope='module')
def talker() -> Iterator[object]:
    """One talker.py process (nodes /rig/ros2cli_talker and hidden /rig/_hidden_helper)."""
    process = harness.start_talker()
    yield process
    process.stop()


def test_node_list_hides_hidden_and_own_node(talker: object) -> None:
    """node list prints sorted full names; hidden nodes only with -a; never the CLI's node."""
    result = harness.run_ros2('node', 'list', '--spin-time', '3')
    assert (result.returncode, result.stdout) == (0, '/rig/ros2cli_talker\n')
    result = harness.run_ros2('node', 'list', '-a', '--spin-time', '3')
    assert (result.returncode, result.stdout) == (0, '/rig/_hidden_helper\n/rig/ros2cli_talker\n')


def test_node_info_sections(talker: object) -> None:
    """node info prints ros2cli's six sections, empty ones as a blank line."""
    result = harness.run_ros2('node', 'info', '/rig/ros2cli_talker')
    assert (result.returncode, result.stdout) == (0, TALKER_INFO)


def test_node_info_unknown_node(talker: object) -> None:
    """An unknown node exits 1 with ros2cli's message."""
    result = harness.run_ros2('node', 'info', '/rig/nobody')
    assert (result.returncode, result.stderr) == (1, "Unable to find node '/rig/nobody'\n")
