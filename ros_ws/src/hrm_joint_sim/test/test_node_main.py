"""Tests of node_main: executor choice, spin until shutdown, bad parameters exit 2."""

import threading

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from hrm_joint_sim.errors import ConfigError
from hrm_joint_sim.node_main import make_executor, run_node, spin_until_shutdown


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


def test_bad_parameter_returns_2_and_prints_it(capfd):
    """A factory raising ConfigError makes run_node return 2 with the message on stderr."""
    def factory():
        raise ConfigError('joint_index', 9, 'one of 1..7')

    assert run_node('joint_controller', factory, []) == 2
    assert 'joint_controller: bad parameter: parameter joint_index=9' in capfd.readouterr().err
    assert not rclpy.ok()
