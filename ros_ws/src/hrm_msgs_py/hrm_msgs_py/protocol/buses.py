"""Which message a 1553B transfer carries: each bus message class names its bus and subaddress.

A `BusMessage` subclass declares `bus` ('joint' or 'ground', the kinds of topics.BUS_TOPICS),
`subaddress` and `transmit` (RT->BC); the registry of each bus, and so `decode_bus_message` and
the command words, come from those declarations alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

from hrm_msgs_py.errors import UnknownTypeError
from hrm_msgs_py.mil1553 import CommandWord
from hrm_msgs_py.protocol.fields import WordMessage

BUS_KINDS = ('joint', 'ground')

_REGISTRY: dict[str, dict[tuple[bool, int], type[BusMessage]]] = {kind: {} for kind in BUS_KINDS}


class BusMessage(WordMessage):
    """A message of one bus at one subaddress and direction (see the module docstring)."""

    SUBADDRESS: ClassVar[int]
    TRANSMIT: ClassVar[bool]

    def __init_subclass__(
        cls, *, bus: str, subaddress: int, transmit: bool, **kwargs: Any
    ) -> None:
        super().__init_subclass__(**kwargs)
        key = (transmit, subaddress)
        if bus not in _REGISTRY or key in _REGISTRY[bus]:
            raise TypeError(f'{cls.__name__}: bus {bus!r} (transmit, subaddress) {key} taken')
        cls.SUBADDRESS, cls.TRANSMIT = subaddress, transmit
        _REGISTRY[bus][key] = cls

    @classmethod
    def command_word(cls, rt_address: int) -> CommandWord:
        """The command word of this message to or from terminal `rt_address`."""
        return CommandWord.data_transfer(rt_address, cls.TRANSMIT, cls.SUBADDRESS, cls.WORDS)


def bus_messages(bus_kind: str) -> Mapping[tuple[bool, int], type[BusMessage]]:
    """The message classes of a bus by (transmit, subaddress)."""
    if bus_kind not in _REGISTRY:
        raise UnknownTypeError(bus_kind, BUS_KINDS)
    return _REGISTRY[bus_kind]


def decode_bus_message(
    bus_kind: str, command: CommandWord, data: Sequence[int]
) -> BusMessage | None:
    """Decode the data of a transfer on bus kind 'joint' or 'ground' (see topics.BUS_TOPICS).

    Returns the message dataclass, or None when the subaddress carries no rig message (mode
    commands, unknown subaddresses); raises a LinkError when it does but the data are bad.
    """
    messages = bus_messages(bus_kind)
    if command.is_mode_command:
        return None
    message_type = messages.get((command.transmit, command.subaddress))
    return None if message_type is None else message_type.from_words(data)
