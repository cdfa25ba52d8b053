"""Tests of `ros2 param list|get|set` (hrm_ros2cli.verb_param) through talker.py's services."""

import importlib.util
from collections.abc import Iterator
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType, ParameterValue

from hrm_ros2cli.verb_param import parameter_label_and_value

_SPEC = importlib.util.spec_from_file_location(
    'ros2cli_harness', Path(__file__).resolve().parent / 'ros2cli_support' / 'harness.py'
)
harness = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(harness)
NODE = '/rig/ros2cli_talker'


@pytest.fixture(scope='module')
def talker() -> Iterator[object]:
    """One talker.py process declaring gain=5, label='rig', frozen_s=1.5 (read-only)."""
    process = harness.start_talker()
    yield process
    process.stop()


def test_param_list(talker: object) -> None:
    """param list <node> prints the declared names sorted, indented by two spaces."""
    result = harness.run_ros2('param', 'list', NODE)
    assert (result.returncode, result.stdout) == (
        0,
        (
            '  frozen_s\n  gain\n  label\n  start_type_description_service\n  use_sim_time\n'
            '  weights\n'
        ),
    )


@pytest.mark.parametrize(
    ('name', 'line'),
    [
        ('gain', 'Integer value is: 5'),
        ('label', 'String value is: rig'),
        ('weights', 'Double values are: [1.0, 2.5]'),
        ('use_sim_time', 'Boolean value is: False'),
    ],
)
def test_param_get(talker: object, name: str, line: str) -> None:
    """param get prints ros2cli's type label and value."""
    result = harness.run_ros2('param', 'get', NODE, name)
    assert (result.returncode, result.stdout) == (0, line + '\n')


def test_param_set_then_get(talker: object) -> None:
    """param set goes through SetParameters; the new value is read back from the node."""
    result = harness.run_ros2('param', 'set', NODE, 'label', 'changed')
    assert (result.returncode, result.stdout) == (0, 'Set parameter successful\n')
    result = harness.run_ros2('param', 'get', NODE, 'label', '--hide-type')
    assert result.stdout == 'changed\n'


def test_param_set_read_only_fails(talker: object) -> None:
    """A refused set prints the node's reason on stderr and exits 1."""
    result = harness.run_ros2('param', 'set', NODE, 'frozen_s', '2.0')
    assert (result.returncode, result.stderr) == (
        1,
        'Setting parameter failed: Trying to set a read-only parameter: frozen_s.\n',
    )


def test_param_errors(talker: object) -> None:
    """An undeclared parameter and an unknown node exit 1 with ros2cli's messages."""
    result = harness.run_ros2('param', 'get', NODE, 'nope')
    assert (result.returncode, result.stderr) == (1, 'Parameter not set\n')
    result = harness.run_ros2('param', 'get', '/rig/nobody', 'gain')
    assert (result.returncode, result.stderr) == (1, 'Node not found\n')


def test_label_for_integer_array() -> None:
    """Integer arrays print as a Python list after 'Integer values are:'."""
    value = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=[1, 2])
    assert parameter_label_and_value(value) == ('Integer values are:', [1, 2])
