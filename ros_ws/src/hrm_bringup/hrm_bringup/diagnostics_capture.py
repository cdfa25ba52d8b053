"""What the demo keeps of /diagnostics while the graph runs: the peak bus utilization and the
growth of the joint bus frame counters over the console run, and the lockstep clock's status.

The subscription lives on the bring-up's watcher node, spun in a background thread (the VR
capture's callbacks run there too), so every access takes the lock.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray

from hrm_bringup.bringup import GraphWatcher
from hrm_msgs_py.conversions import backlog_qos
from hrm_msgs_py.diagnostics import (
    JOINT_BUS_STATUS,
    LOCKSTEP_CLOCK_STATUS,
    RIG_STATUS,
    subject_of,
)
from hrm_msgs_py.topics import DIAGNOSTICS_TOPIC


@dataclass(frozen=True)
class DiagnosticsRecord:
    """The diagnostics figures of a run."""

    utilization: dict[str, dict[str, float]]  # status name -> value name -> peak (0..1)
    frames: dict[str, int]  # FRAME_KEYS -> count since the graph started, summed over statuses
    lockstep: dict[str, str]  # the clock's last lockstep status values


def _number(text: str) -> float | None:
    """A diagnostics value as a number; None for the ones that are not ('n/a')."""
    try:
        return float(text)
    except ValueError:
        return None


FRAME_KEYS = ('frames', 'missed_frames', 'frame_overruns', 'no_responses')  # counters
BACKLOG_DEPTH = 1000
"""Unread diagnostics kept: minutes of the 11 nodes' reports. With the topic's 10, one of two
demos on a host loaded four times over lost the report of START's window, and so the peak."""
JOINT_BUS_SUBJECTS = frozenset({RIG_STATUS, *JOINT_BUS_STATUS.values()})
"""The central controller's statuses of the joint bus it controls."""


class DiagnosticsCollector:
    """Keeps the peak bus-utilization values (per diagnostics period) and the latest frame
    counters (frames started and missed, overruns, no-responses) published on /diagnostics.

    The counters are the central controller's own, from its start with the graph: the latest
    one heard before the console paused the clock at the task's end is the same in every run.
    Growth since the first one heard was not: that one depends on when this subscription
    matched while the clock ran on (a two-demo test saw 80 and 60 frames, bags identical)."""

    def __init__(self, watcher: GraphWatcher) -> None:
        self.values: dict[str, dict[str, float]] = {}
        self.frames: dict[str, dict[str, int]] = {}
        self.lockstep: dict[str, str] = {}  # the clock's last lockstep status values
        self._lock = threading.Lock()
        self._watcher = watcher
        self.subscription = watcher.node.create_subscription(
            DiagnosticArray,
            DIAGNOSTICS_TOPIC,
            self._on_diagnostics,
            backlog_qos(DIAGNOSTICS_TOPIC, BACKLOG_DEPTH),
        )
        watcher.spin_in_background()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        with self._lock:
            for status in msg.status:
                if subject_of(status.name) == LOCKSTEP_CLOCK_STATUS:
                    self.lockstep = {kv.key: kv.value for kv in status.values}
                found = {
                    kv.key: _number(kv.value) for kv in status.values if 'utilization' in kv.key
                }
                found = {key: value for key, value in found.items() if value is not None}
                if found:  # the peak of each figure over the run's diagnostics windows
                    kept = self.values.setdefault(status.name, {})
                    for key, value in found.items():
                        kept[key] = max(value, kept.get(key, value))
                if subject_of(status.name) not in JOINT_BUS_SUBJECTS:
                    continue
                frames = {
                    kv.key: int(_number(kv.value) or 0)
                    for kv in status.values
                    if kv.key in FRAME_KEYS
                }
                if frames:
                    self.frames[status.name] = frames

    def stop(self) -> DiagnosticsRecord:
        """Stop listening: the utilization values per status, and each frame counter's latest
        value, summed over the statuses."""
        self._watcher.stop_spinning()
        with self._lock:
            totals = dict.fromkeys(FRAME_KEYS, 0)
            for counters in self.frames.values():
                for key, count in counters.items():
                    totals[key] += count
            return DiagnosticsRecord(dict(self.values), totals, dict(self.lockstep))
