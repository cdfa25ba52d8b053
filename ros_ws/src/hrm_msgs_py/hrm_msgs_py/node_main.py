"""The Jazzy start-up/shutdown idiom shared by every executable of the rig, on the events executor.

rclpy's experimental EventsExecutor (C++ event queue) is used when available: measured here with
the clock, 7 joint controllers and the central controller on one executor at real-time factor 1,
it keeps every 50 ms frame clean where the SingleThreadedExecutor (which rebuilds its wait set
for every callback) misses most answers. Its `spin()` was measured to busy-loop and not return on
shutdown in rclpy 7.1.6, so nodes spin with `spin_once` until the context is shut down.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Mapping

import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # an rclpy without the experimental events executor
    EventsExecutor = None


def make_executor(context: rclpy.context.Context | None = None) -> Executor:
    """An EventsExecutor when rclpy has one, else a SingleThreadedExecutor."""
    if EventsExecutor is not None:
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin_until_shutdown(executor: Executor, context: rclpy.context.Context | None = None) -> None:
    """Process callbacks until the context is shut down (Ctrl-C, SIGTERM handler, shutdown)."""
    context = context or rclpy.get_default_context()
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        return


def leave_lockstep(node: Node) -> None:
    """Tell the lockstep clock this node is gone (when it has a NodeTime and can still talk)."""
    node_time = getattr(node, 'node_time', None)
    if node_time is not None:
        # The context may already be shut down (Ctrl-C): the clock's grace period then tells.
        with contextlib.suppress(Exception):
            node_time.close()


def run_node(
    executable: str,
    factory: Callable[[], Node],
    args: list[str] | None,
    start_errors: Mapping[type[Exception], tuple[str, str]] | None = None,
) -> int:
    """Init, build the node, spin until Ctrl-C or shutdown, clean up; 2 on a bad start.

    `start_errors` maps the exceptions a node raises for a bad configuration to (what went
    wrong, a hint), printed as `executable: what: error hint`; a rejected ROS parameter is
    always 'bad parameter'. An RCLError (a RuntimeError) raised because the context was shut
    down under us (a signal arriving while the node is still starting or between two waits) is a
    shutdown, not a crash.
    """
    known = {InvalidParameterValueException: ('bad parameter', ''), **(start_errors or {})}
    rclpy.init(args=args)
    node = None
    executor = make_executor()
    try:
        node = factory()
        executor.add_node(node)
        spin_until_shutdown(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except tuple(known) as error:
        what, hint = next(v for k, v in known.items() if isinstance(error, k))
        print(f'{executable}: {what}: {error}' + (f' {hint}' if hint else ''), file=sys.stderr)
        return 2
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            leave_lockstep(node)
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
