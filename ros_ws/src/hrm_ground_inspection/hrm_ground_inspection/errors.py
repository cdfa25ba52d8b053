"""Exceptions of the ground inspection package: one base, each carrying what is needed to debug.

Link-level bad input (parity, CRC, tags, replays) is hrm_msgs_py.errors.LinkError and is counted,
not raised past the node boundary; a bad parameter is hrm_msgs_py.errors.ConfigError, as in every
package; these are the recorder's and the message definitions' errors.
"""

from __future__ import annotations


class GroundInspectionError(Exception):
    """Base of every error raised by hrm_ground_inspection."""


class MessageDefinitionError(GroundInspectionError):
    """A message type whose .msg definition cannot be found in the ament index."""

    def __init__(self, type_name: str, reason: str, searched: tuple[str, ...] = ()) -> None:
        self.type_name = type_name
        self.reason = reason
        self.searched = searched
        where = f' (searched {", ".join(searched)})' if searched else ''
        super().__init__(f'no message definition for {type_name}: {reason}{where}')


class RecorderError(GroundInspectionError):
    """Misuse of the bag recorder or an unreadable bag (path and reason)."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f'bag {path}: {reason}')


class UnknownRecordTopicError(RecorderError):
    """A message for a topic the recorder was not opened with; lists the recorded topics."""

    def __init__(self, path: str, topic: str, known: tuple[str, ...]) -> None:
        self.topic = topic
        self.known = known
        super().__init__(path, f'topic {topic!r} is not recorded; recorded: {", ".join(known)}')
