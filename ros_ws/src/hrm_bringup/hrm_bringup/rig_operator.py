"""The hands of a scripted experiment on a running graph: parameter calls, the clock, /diagnostics.

A fault campaign or a test stops the lockstep clock at a known instant (`run_until_paused`),
injects a fault there with the same parameter calls a user makes with `ros2 param set`, resumes,
and reads what the rig reported on /diagnostics, kept by stamp so a report is matched to the
simulated instant it describes. Give it the bring-up watcher's context (`graph.watcher.context`)
so the process keeps one DDS participant: with two, Fast DDS 2.14 was seen to deadlock in
intraprocess delivery while the second one's endpoints were destroyed (a participant of the
bring-up closing after a node of the graph had been SIGKILLed).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from hrm_msgs_py.diagnostics import LOCKSTEP_CLOCK_STATUS, subject_of
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC

_LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


@dataclass(frozen=True)
class Report:
    """One DiagnosticStatus as received."""

    level: str  # OK, WARN, ERROR, STALE
    message: str
    values: dict[str, str]


class RigOperator:
    """Parameter clients of the graph's nodes and every /diagnostics status by stamp."""

    def __init__(self, name: str = 'rig_operator', context: Context | None = None) -> None:
        self._owns_context = context is None
        self.context = context or Context()
        if self._owns_context:
            rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict[str, AsyncParameterClient] = {}
        self.reports: dict[int, dict[str, Report]] = {}
        """stamp [ns, sim] -> status name -> report."""
        self.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, 1000
        )

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        at = self.reports.setdefault(stamp, {})
        for status in msg.status:
            level = (
                status.level
                if isinstance(status.level, int)
                else int.from_bytes(status.level, 'little')
            )
            at[status.name] = Report(
                _LEVELS.get(level, str(level)),
                status.message,
                {kv.key: kv.value for kv in status.values},
            )

    def latest(self, name: str) -> Report | None:
        """The newest report of the status `name`."""
        for stamp in sorted(self.reports, reverse=True):
            if name in self.reports[stamp]:
                return self.reports[stamp][name]
        return None

    def spin_until(self, done: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Spin until `done()` (AssertionError naming `what` after `timeout_s` wall seconds)."""
        deadline = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > deadline:
                clock = self.latest_clock()
                raise AssertionError(
                    f'timed out after {timeout_s:g} s waiting for {what}; '
                    f'the clock said {clock.values if clock else "nothing"}'
                )
            self.executor.spin_once(timeout_sec=0.05)

    def report_at(self, name: str, at_or_after_s: float) -> Report | None:
        """The first report of status `name` stamped at or after the instant (None: none yet)."""
        floor_ns = round(at_or_after_s * 1e9)
        for stamp in sorted(s for s in self.reports if s >= floor_ns):
            if name in self.reports[stamp]:
                return self.reports[stamp][name]
        return None

    def settle(self, names: tuple[str, ...], timeout_s: float = 30.0) -> None:
        """With the clock paused, wait until each status in `names` stamped at the last whole
        second the clock granted has arrived. Under load DDS delivers a report well after the
        clock paused; a judge reading the reports before then misses the last one."""
        clock = self.latest_clock()
        granted_s = float(clock.values.get('sim_time_s', 0.0)) if clock else 0.0
        last_whole_s = float(int(granted_s))
        self.spin_until(
            lambda: all(self.report_at(n, last_whole_s) for n in names),
            timeout_s,
            f'the reports {list(names)} of {last_whole_s:g} s',
        )

    def latest_clock(self) -> Report | None:
        """The newest report of the lockstep clock."""
        for stamp in sorted(self.reports, reverse=True):
            for name, report in self.reports[stamp].items():
                if subject_of(name) == LOCKSTEP_CLOCK_STATUS:
                    return report
        return None

    def _client(self, node_name: str) -> AsyncParameterClient:
        if node_name not in self._clients:
            client = AsyncParameterClient(self.node, node_name)
            if not client.wait_for_services(timeout_sec=30.0):
                raise AssertionError(f'no parameter services of {node_name}')
            self._clients[node_name] = client
        return self._clients[node_name]

    def set(self, node_name: str, **values: object) -> None:
        """Set parameters of a node (AssertionError with the node's reasons when refused)."""
        future = self._client(node_name).set_parameters(
            [Parameter(k, value=v) for k, v in values.items()]
        )
        self.spin_until(future.done, 30.0, f'{node_name} parameters')
        results = future.result().results
        if not all(r.successful for r in results):
            raise AssertionError(f'{node_name} refused {values}: {[r.reason for r in results]}')

    def get(self, node_name: str, name: str) -> object:
        """A parameter's value."""
        future = self._client(node_name).get_parameters([name])
        self.spin_until(future.done, 30.0, f'{node_name} {name}')
        return parameter_value_to_python(future.result().values[0])

    def run_until_paused(
        self, pause_at_s: float, timeout_s: float = 120.0, done: Callable[[], bool] | None = None
    ) -> None:
        """Resume the clock and wait until it has paused again before `pause_at_s` (or until
        `done()` says waiting is pointless, e.g. the task ended and something else paused it)."""
        self.set('sim_clock', pause_at_s=pause_at_s)
        self.set('sim_clock', paused=False)
        self.wait_paused(timeout_s, f'the clock to pause before {pause_at_s} s', done)

    def wait_paused(
        self, timeout_s: float, what: str, done: Callable[[], bool] | None = None
    ) -> None:
        """Wait until the clock reports itself paused."""
        last_poll = [0.0]

        def paused() -> bool:
            if done is not None and done():
                return True
            if time.monotonic() - last_poll[0] < 0.2:
                return False
            last_poll[0] = time.monotonic()
            return self.get('sim_clock', 'paused') is True

        self.spin_until(paused, timeout_s, what)

    def close(self) -> None:
        """Destroy the node (and the context when it is this operator's own)."""
        self.executor.shutdown()
        self.node.destroy_node()
        if self._owns_context:
            rclpy.shutdown(context=self.context)
