"""The Jazzy start-up/shutdown idiom shared by every executable of the rig, on the events executor.

rclpy's experimental EventsExecutor (C++ event queue) is used when available: measured here with
the clock, 7 joint controllers and the central controller on one executor at real-time factor 1,
it keeps every 50 ms frame clean where the SingleThreadedExecutor (which rebuilds its wait set
for every callback) misses most answers. Its `spin()` was measured to busy-loop and not return on
shutdown in rclpy 7.1.6, so nodes spin with `spin_once` until the context is shut down.

SIGINT and SIGTERM stop a node between callbacks, not inside one: rclpy's own handlers raise
KeyboardInterrupt wherever the interpreter is, and the events executor logged that as a FATAL
"Exception in 'subscriptions' callback" at many a normal shutdown. The node also still has its
context when it leaves the lockstep, so the clock hears the leave instead of waiting out its
grace period. A second signal interrupts at once (a shutdown that hangs).

Every node process prints the Python stacks of all its threads to stderr (its log) on SIGUSR1
(faulthandler, from C: it works while a thread is stuck holding the GIL): the bring-up sends it
to a node that is not up in time, or that does not stop, before giving up on it.

A node refuses to start with a parameter it does not declare (`-p`, a params file): rclpy keeps
such an override without a word and never applies it, so a misspelt `-p speed_limt_rad_s:=0.1`
would otherwise run with the default.
"""

from __future__ import annotations

import contextlib
import faulthandler
import functools
import signal
import sys
from collections.abc import Callable, Mapping
from types import FrameType

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import InvalidParameterValueException, ParameterNotDeclaredException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.parameters import UnknownParameterError

faulthandler.register(signal.SIGUSR1, all_threads=True)

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # an rclpy without the experimental events executor
    EventsExecutor = None


def make_executor(context: rclpy.context.Context | None = None) -> Executor:
    """An EventsExecutor when rclpy has one, else a SingleThreadedExecutor."""
    if EventsExecutor is not None:
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


class StopSignals:
    """SIGINT and SIGTERM ask the spin loop to stop once the running callback has returned; a
    second one raises KeyboardInterrupt where the interpreter is."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self._previous = {n: signal.signal(n, self._on_signal) for n in self.SIGNALS}

    def restore(self) -> None:
        """Put back the handlers there were before (run_node called in a test process)."""
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True


def spin_until_shutdown(
    executor: Executor,
    context: rclpy.context.Context | None = None,
    stop: StopSignals | None = None,
) -> None:
    """Process callbacks until the context is shut down, or `stop` was signalled."""
    context = context or rclpy.get_default_context()
    try:
        while context.ok() and not (stop is not None and stop.requested):
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        return


class RigNode(Node):
    """The base of every node of the rig: a refused parameter change names the parameter.

    rclpy 7.1.6 refuses a wrong type with "Wrong parameter type, expected 'Type.DOUBLE' got
    'Type.STRING'" and an undeclared name with "Invalid access to undeclared parameter(s): []"
    (its list emptied by `any()` on a generator) before any node callback runs; `ros2 param set`
    shows that reason, so the operator would not learn which parameter was meant. Both
    parameter services go through `set_parameters_atomically`, which this fixes.

    A node whose construction raises (a refused parameter, Ctrl-C while starting) is destroyed
    before the error goes on: nobody holds it to destroy, and in a process that lives on (a
    test worker, a composed graph) it stayed in the ROS graph, where `ros2 node list` showed it.
    """

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if '__init__' in cls.__dict__:
            cls.__init__ = _destroyed_if_it_raises(cls.__dict__['__init__'])

    def set_parameters_atomically(self, parameter_list: list[Parameter]) -> SetParametersResult:
        undeclared = [p.name for p in parameter_list if not self.has_parameter(p.name)]
        if undeclared:
            raise ParameterNotDeclaredException(undeclared)
        result = super().set_parameters_atomically(parameter_list)
        names = [p.name for p in parameter_list]
        if not result.successful and not any(name in result.reason for name in names):
            result.reason = f'{", ".join(names)}: {result.reason}'
        return result


def _destroyed_if_it_raises(init: Callable[..., None]) -> Callable[..., None]:
    """`init`, destroying the half-built node when it raises. The base Node's destroy_node: a
    subclass's own may need what the failed construction never made."""

    @functools.wraps(init)
    def construct(self: Node, *args: object, **kwargs: object) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            with contextlib.suppress(Exception):  # no handle when Node.__init__ itself failed
                Node.destroy_node(self)
            raise

    return construct


def reject_unknown_parameters(node: Node) -> None:
    """Raise UnknownParameterError naming the start-up parameters `node` does not declare.

    Call it once the node has declared its parameters (at the end of its construction).
    """
    overrides = node._parameter_overrides  # rclpy's only record of the start-up parameters
    unknown = sorted(name for name in overrides if not node.has_parameter(name))
    if unknown:
        declared = ', '.join(sorted(node.get_parameters_by_prefix('')))
        also = f' (also unknown: {", ".join(unknown[1:])})' if unknown[1:] else ''
        raise UnknownParameterError(
            unknown[0],
            overrides[unknown[0]].value,
            f'a parameter {node.get_fully_qualified_name()} declares{also}: {declared}',
        )


def leave_lockstep(node: Node) -> None:
    """Tell the lockstep clock this node is gone (when it has a NodeTime and can still talk)."""
    node_time = getattr(node, 'node_time', None)
    if node_time is not None:
        # The context may already be shut down (from outside): the clock's grace period tells.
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
    wrong, a hint), printed as `executable: what: error hint`; a rejected ROS parameter or a
    ConfigError is 'bad parameter' unless `start_errors` says otherwise, a start-up parameter
    the node does not declare 'unknown parameter'. An RCLError (a RuntimeError) raised because
    the context was shut down under us is a shutdown, not a crash.
    """
    known = {
        InvalidParameterValueException: ('bad parameter', ''),
        UnknownParameterError: ('unknown parameter', ''),
        ConfigError: ('bad parameter', ''),
        **(start_errors or {}),
    }
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals()
    node = None
    executor = make_executor()
    try:
        node = factory()
        reject_unknown_parameters(node)
        executor.add_node(node)
        spin_until_shutdown(executor, stop=stop)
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
        stop.restore()
    return 0
