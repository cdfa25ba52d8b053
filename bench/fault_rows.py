"""One row of the fault campaign's table (bench/FAULTS.md), and the table itself.

Every part of the campaign (the graph runs, the link faults, the security and bad-input checks)
returns `FaultRow`s; `faults.py` prints them as one table. A row is a measurement, not a claim:
`holds` is False when the measured behaviour misses what the row requires, and `note` says why.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from bench_common import markdown_table

COLUMNS = (
    'fault',
    'when injected',
    'frames to detection',
    'what /diagnostics said',
    'how the rig reacted',
    'task outcome',
    'data lost',
    'holds',
)


@dataclass(frozen=True)
class FaultRow:
    """What one injected fault did, measured."""

    fault: str  # what was injected, e.g. 'joint 4: no response'
    injected: str  # when and where, e.g. 't = 5.00 s sim, mid-motion' or '1e5 inputs'
    detection_frames: str  # minor frames (50 ms) from injection to the report, or '-' / 'n/a'
    diagnostics: str  # the status line that reported it (name: level, message)
    reaction: str  # what the rig did (hold, retry on bus B, locked joint 4 and went on ...)
    outcome: str  # the task's end state, or the count refused of the count sent
    data_lost: str  # messages lost, e.g. '0 of 22427' or '1 chunk (312 messages)'
    holds: bool  # every requirement of the row met
    note: str = ''  # why it does not hold, or what was measured beside it

    def cells(self) -> list[str]:
        verdict = 'yes' if self.holds else f'**NO**: {self.note}' if self.note else '**NO**'
        return [
            self.fault,
            self.injected,
            self.detection_frames,
            self.diagnostics,
            self.reaction,
            self.outcome,
            self.data_lost,
            verdict,
        ]


def _escape(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def fault_table(rows: Sequence[FaultRow]) -> str:
    """The rows as one markdown table (pipes in the cells escaped)."""
    return markdown_table(COLUMNS, [[_escape(c) for c in row.cells()] for row in rows])
