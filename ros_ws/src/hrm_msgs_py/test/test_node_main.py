"""Tests of node_main: executor choice, spin until shutdown, bad or unknown parameters exit 2,
refusals that name the parameter."""

import signal
import subprocess
import sys
import threading

import pytest
import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.node_main import (
    RigNode,
    make_executor,
    reject_unknown_parameters,
    run_node,
    spin_until_shutdown,
)
from hrm_msgs_py.parameters import UnknownParameterError


def test_make_executor_gives_the_events_executor_and_spins_until_shutdown():
    """This rclpy has the events executor (not the wait-set one); spinning ends at shutdown."""
    context = Context()
    rclpy.init(context=context)
    try:
        executor = make_executor(context)
        assert not isinstance(executor, SingleThreadedExecutor)
        assert 'Events' in type(executor).__name__
        threading.Timer(0.3, lambda: rclpy.shutdown(context=context)).start()
        spin_until_shutdown(executor, context)
        assert not context.ok()
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


class _BadIndexError(ValueError):
    pass


def test_bad_parameter_returns_2_and_prints_it(capfd):
    """A factory raising a declared start error makes run_node return 2 with the message (and
    the hint) on stderr."""

    def factory():
        raise _BadIndexError('joint_index=9: one of 1..7')

    errors = {_BadIndexError: ('bad parameter', '(see --help)')}
    assert run_node('joint_controller', factory, [], errors) == 2
    assert (
        'joint_controller: bad parameter: joint_index=9: one of 1..7 (see --help)'
        in capfd.readouterr().err
    )
    assert not rclpy.ok()


def test_unknown_start_up_parameter_returns_2_naming_it_and_the_declared_ones(capfd):
    """A `-p` parameter the node does not declare stops run_node with 2, the message naming it
    and listing the parameters the node has."""
    args = ['probe', '--ros-args', '-p', 'speed_limt_rad_s:=0.1']
    assert run_node('probe', lambda: Node('probe'), args) == 2
    err = capfd.readouterr().err
    assert 'probe: unknown parameter: parameter speed_limt_rad_s=0.1 is invalid' in err
    assert 'a parameter /probe declares' in err and 'use_sim_time' in err
    assert not rclpy.ok()


def test_declared_start_up_parameters_pass_the_check(tmp_path):
    """Parameters the node declares, from `-p` and from a wildcard params file, are accepted;
    an undeclared one in the file is named."""
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    gain: 2.0\n    gian: 3.0\n')
    context = Context()
    rclpy.init(
        context=context,
        args=['--ros-args', '-p', 'use_sim_time:=false', '--params-file', str(params)],
    )
    try:
        node = Node('probe', context=context)
        node.declare_parameter('gain', 1.0)
        with pytest.raises(UnknownParameterError, match=r'parameter gian=3\.0'):
            reject_unknown_parameters(node)
        node.declare_parameter('gian', 1.0)
        reject_unknown_parameters(node)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_rig_node_refusals_name_the_parameter():
    """A wrong type and an undeclared name are refused naming the parameter (rclpy alone says
    "Wrong parameter type ..." and "undeclared parameter(s): []"); a range refusal keeps its
    own reason; an accepted value is set."""
    context = Context()
    rclpy.init(context=context)
    try:
        node = RigNode('probe', context=context)
        node.declare_parameter(
            'gain',
            1.0,
            ParameterDescriptor(
                floating_point_range=[FloatingPointRange(from_value=0.0, to_value=2.0, step=0.0)]
            ),
        )
        wrong = node.set_parameters_atomically([Parameter('gain', value='fast')])
        assert not wrong.successful and wrong.reason.startswith('gain: Wrong parameter type')
        out_of_range = node.set_parameters_atomically([Parameter('gain', value=3.0)])
        assert not out_of_range.successful and 'gain' in out_of_range.reason
        with pytest.raises(ParameterNotDeclaredException, match=r"\['gian'\]"):
            node.set_parameters_atomically([Parameter('gian', value=1.0)])
        assert node.set_parameters_atomically([Parameter('gain', value=1.5)]).successful
        assert node.get_parameter('gain').value == 1.5
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


BUSY_NODE = """
import sys, time
from rclpy.node import Node
from hrm_msgs_py.node_main import run_node

class Busy(Node):
    def __init__(self):
        super().__init__('busy_probe')
        self.create_timer(0.01, self.work)

    def work(self):
        print('in callback', flush=True)
        until = time.monotonic() + 1.0
        while time.monotonic() < until:
            pass
        print('callback done', flush=True)

sys.exit(run_node('busy_probe', Busy, sys.argv))
"""


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_inside_a_callback_stops_the_node_after_it_cleanly(signum):
    """rclpy's own handlers raised KeyboardInterrupt inside the running callback, which the
    events executor logged as a FATAL exception at a normal Ctrl-C. Now the callback finishes,
    the node stops, exit 0, nothing in stderr."""
    process = subprocess.Popen(
        [sys.executable, '-c', BUSY_NODE],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert process.stdout.readline() == 'in callback\n'
        process.send_signal(signum)
        out, err = process.communicate(timeout=30)
    finally:
        process.kill()
        process.wait()
    assert process.returncode == 0, err
    assert out.startswith('callback done\n')
    assert 'Exception' not in err and 'KeyboardInterrupt' not in err and 'FATAL' not in err


class _HalfBuilt(RigNode):
    """Refuses its start after making a timer: the timer's bound callback keeps the node alive
    (a reference cycle) where garbage collection would free a node with no entities."""

    def __init__(self, **node_kwargs: object) -> None:
        super().__init__('half_built', **node_kwargs)
        self.create_timer(1.0, self._tick)
        raise ConfigError('gain', 3.0, 'refused while starting')

    def _tick(self) -> None:
        pass


def test_a_node_whose_construction_raises_leaves_the_graph():
    """Nobody holds a node whose constructor raised: RigNode destroys it, or it stays in the
    ROS graph for the life of the process (a test worker's `ros2 node list` listed a
    /ground_inspection and a /sim_clock from refused starts of earlier tests)."""
    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError, match='refused while starting'):
            _HalfBuilt(context=context)
        probe = Node('probe', context=context)
        assert probe.get_node_names() == ['probe']
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
