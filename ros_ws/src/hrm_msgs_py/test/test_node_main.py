"""Tests of node_main: executor choice, spin until shutdown, bad parameters exit 2."""

import threading

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from hrm_msgs_py.node_main import make_executor, run_node, spin_until_shutdown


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
    assert ('joint_controller: bad parameter: joint_index=9: one of 1..7 (see --help)'
            in capfd.readouterr().err)
    assert not rclpy.ok()
