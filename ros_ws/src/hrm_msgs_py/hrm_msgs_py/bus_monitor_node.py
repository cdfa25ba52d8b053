"""Bus monitor node (`ros2 run hrm_msgs_py bus_monitor`): the 1553B monitor terminal of the rig.

Subscribes to the bus topics, prints one line per transfer on stdout and republishes the same
line as std_msgs/String on topics.BUS_MONITOR_TOPIC: a line is what a user wants to `ros2 topic
echo` or grep, and one string per transfer keeps the summary readable without a custom message
type; the per-bus counts (transfers, no responses, errors by class, status flags) go to
/diagnostics where tools expect structured health data.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import String, UInt32MultiArray

from hrm_msgs_py.bus_monitor import BusMonitor, MonitorEvent
from hrm_msgs_py.conversions import line_to_msg, segments_from_msg, topic_qos
from hrm_msgs_py.diagnostics import (
    OK,
    WARN,
    bus_channel_subject,
    diagnostic_array,
    diagnostic_status,
    sorted_values,
    status_name,
)
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_parameters import BUS_CHANNEL_TOPICS, BUS_MONITOR
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    BUS_MONITOR_TOPIC,
    BUS_TOPICS,
    DIAGNOSTICS_TOPIC,
)


@dataclass(frozen=True)
class BusMonitorConfig:
    """Parameters of the bus monitor node (checked by its table, BUS_MONITOR)."""

    channels: tuple[str, ...]
    response_timeout_s: float
    diagnostics_period_s: float
    print_lines: bool


class BusMonitorNode(RigNode):
    """Monitor terminal on every configured bus channel."""

    def __init__(self, node_name: str = 'bus_monitor', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        self.node_time = NodeTime(self)
        self.config = self._read_config()
        self._monitors: dict[str, BusMonitor] = {}
        for channel in self.config.channels:
            topic = BUS_CHANNEL_TOPICS[channel]
            kind, bus = BUS_TOPICS[topic]
            self._monitors[topic] = BusMonitor(kind, bus, self.config.response_timeout_s)
            self.node_time.subscription(
                UInt32MultiArray, topic, lambda msg, topic=topic: self._on_segment(topic, msg)
            )
        self._summary_pub = self.create_publisher(
            String, BUS_MONITOR_TOPIC, topic_qos(BUS_MONITOR_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self._last_counts = {topic: {} for topic in self._monitors}
        self.node_time.every(self.config.response_timeout_s / 2.0, self._on_poll)
        self.node_time.every(self.config.diagnostics_period_s, self._on_diagnostics)
        self.get_logger().info(
            f'monitoring {", ".join(BUS_CHANNEL_TOPICS[c] for c in self.config.channels)}'
        )

    def _read_config(self) -> BusMonitorConfig:
        values = declare(self, BUS_MONITOR)
        return BusMonitorConfig(
            values['channels'],
            values['response_timeout_s'],
            values['diagnostics_period_s'],
            values['print_lines'],
        )

    def _now_s(self) -> float:
        return self.node_time.now_s()

    def _on_segment(self, topic: str, msg: UInt32MultiArray) -> None:
        monitor = self._monitors[topic]
        try:
            segments = segments_from_msg(msg)
        except LinkError as error:
            self._emit([monitor.report_error(error, self._now_s(), 'carrier message')])
            return
        for segment in segments:
            self._emit(monitor.on_segment(segment, self._now_s()))

    def _on_poll(self) -> None:
        now_s = self._now_s()
        for monitor in self._monitors.values():
            self._emit(monitor.poll(now_s))

    def _emit(self, events: list[MonitorEvent]) -> None:
        for event in events:
            if self.config.print_lines:
                print(event.line, flush=True)
            self._summary_pub.publish(line_to_msg(event.line))

    def _on_diagnostics(self) -> None:
        statuses = []
        for topic, monitor in self._monitors.items():
            counts = dict(monitor.counts)
            previous = self._last_counts[topic]
            new_trouble = any(
                counts.get(key, 0) > previous.get(key, 0) for key in ('errors', 'no_responses')
            )
            self._last_counts[topic] = counts
            statuses.append(
                diagnostic_status(
                    status_name(self.get_name(), bus_channel_subject(monitor.channel, topic)),
                    topic,
                    WARN if new_trouble else OK,
                    'errors or no responses in the last period' if new_trouble else 'ok',
                    sorted_values(counts),
                )
            )
        self._diagnostics_pub.publish(diagnostic_array(self.node_time.now().to_msg(), statuses))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_msgs_py bus_monitor`."""
    return run_node('bus_monitor', BusMonitorNode, args)


if __name__ == '__main__':
    sys.exit(main())
