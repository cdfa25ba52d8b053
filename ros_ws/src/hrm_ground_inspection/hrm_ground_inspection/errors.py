"""Exceptions of the ground inspection package: one base, each carrying what is needed to debug.

Link-level bad input (parity, CRC, tags, replays) is hrm_msgs_py.errors.LinkError and is counted,
not raised past the node boundary; these are misuse and configuration errors of this package.
"""

from __future__ import annotations


class GroundInspectionError(Exception):
    """Base of every error raised by hrm_ground_inspection."""


class ConfigError(GroundInspectionError):
    """A parameter outside its valid range: names the parameter, the value and what is valid."""

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f'parameter {name}={value!r} is invalid: expected {expected}')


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
