"""Tests of hrm_bringup.diagnostics_capture: the demo's /diagnostics reader loses no report
while its thread is busy."""

from __future__ import annotations

import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from hrm_bringup.bringup import GraphWatcher
from hrm_bringup.diagnostics_capture import DiagnosticsCollector
from hrm_msgs_py.diagnostics import OK, diagnostic_array, diagnostic_status
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC

REPORTS = 50


def test_a_busy_collector_keeps_the_peak_of_every_report():
    """50 reports sent while the collector's thread takes nothing (its spinning stopped, as a
    busy thread would): the first one carries the peak utilization. The topic's own queue of 10
    keeps only the last 10, so the peak would be lost; the collector's backlog keeps them all."""
    context = Context()
    rclpy.init(context=context)
    talker = Node('diagnostics_capture_test_talker', context=context)
    # the writer keeps them all, so only the reader's queue can lose any
    publisher = talker.create_publisher(
        DiagnosticArray,
        DIAGNOSTICS_TOPIC,
        QoSProfile(depth=REPORTS, reliability=ReliabilityPolicy.RELIABLE),
    )
    watcher = GraphWatcher('diagnostics_capture_test_watcher')
    collector = DiagnosticsCollector(watcher)
    try:
        assert watcher.wait_until_matched([collector.subscription], 20.0)
        watcher.stop_spinning()
        for i in range(REPORTS):
            utilization = 0.9 if i == 0 else 0.1
            status = diagnostic_status(
                'bus: joint bus A', 'test', OK, 'ok', {'utilization': utilization}
            )
            publisher.publish(diagnostic_array(talker.get_clock().now().to_msg(), [status]))
        time.sleep(1.0)  # every report is in the reader's queue
        watcher.spin_in_background()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not _peak_heard(collector):
            time.sleep(0.02)
        record = collector.stop()
        assert record.utilization == {'bus: joint bus A': {'utilization': 0.9}}
    finally:
        watcher.close()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)


def _peak_heard(collector: DiagnosticsCollector) -> bool:
    with collector._lock:
        return collector.values.get('bus: joint bus A', {}).get('utilization') == 0.9
