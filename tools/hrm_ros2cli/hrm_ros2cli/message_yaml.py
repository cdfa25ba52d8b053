"""Message <-> ordered dict <-> YAML/CSV with the exact semantics of rosidl_runtime_py.

`ros2 topic echo` prints `message_to_yaml(msg)` and `ros2 topic pub` fills a message with
`set_message_fields(msg, yaml.safe_load(text))`; both work on any generated message class by
introspection (`get_fields_and_field_types()`, `SLOT_TYPES`, `__slots__`), with no per-type code.
Pure: imports numpy, yaml and rosidl_parser, never rclpy.
"""

import array
import importlib
import sys
from collections import OrderedDict
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy
import rosidl_parser.definition as idl
import yaml

from hrm_ros2cli.errors import FieldError

_SEQUENCE_TYPES = (list, tuple, array.array, numpy.ndarray)
_HEADER_CLASS = 'std_msgs.msg._header.Header'
_TIME_CLASS = 'builtin_interfaces.msg._time.Time'


class _OrderedDumper(yaml.Dumper):
    """yaml.Dumper that writes an OrderedDict as a plain mapping in insertion order."""


def _represent_ordered_dict(dumper: yaml.Dumper, data: OrderedDict) -> yaml.MappingNode:
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.MappingNode('tag:yaml.org,2002:map', items)


_OrderedDumper.add_representer(OrderedDict, _represent_ordered_dict)


def _idl_type_name(value_type: Any) -> str:
    """The element type name ros2cli shows in an abbreviated array ('double', 'pkg/msg/T')."""
    if isinstance(value_type, idl.BasicType):
        return value_type.typename
    if isinstance(value_type, idl.AbstractString):
        return 'string'
    if isinstance(value_type, idl.AbstractWString):
        return 'wstring'
    if isinstance(value_type, idl.NamedType):
        return value_type.name
    if isinstance(value_type, idl.NamespacedType):
        return '/'.join(value_type.namespaced_name())
    return 'unknown'


def abbreviate_array(value: Any, field_type: Any) -> str:
    """Return the `--no-arr` placeholder for an array or sequence field."""
    element = _idl_type_name(field_type.value_type)
    if isinstance(field_type, idl.Array):
        return f'<array type: {element}[{field_type.size}]>'
    if isinstance(field_type, idl.BoundedSequence):
        return f'<sequence type: {element}[{field_type.maximum_size}], length: {len(value)}>'
    if isinstance(field_type, idl.UnboundedSequence):
        return f'<sequence type: {element}, length: {len(value)}>'
    return 'unknown'


def message_to_ordereddict(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False
) -> OrderedDict:
    """Return the fields of `msg` in .msg order, values converted to plain Python values."""
    result: OrderedDict = OrderedDict()
    for name, field_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
        result[name] = _convert_value(
            getattr(msg, name, None),
            field_type=field_type,
            truncate_length=truncate_length,
            no_arr=no_arr,
            no_str=no_str,
        )
    return result


def _convert_value(
    value: Any,
    *,
    field_type: Any = None,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
) -> Any:
    """Convert one field value the way rosidl_runtime_py does (bytes as text, arrays as lists)."""

    def convert(item: Any) -> Any:
        return _convert_value(item, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)

    if isinstance(value, bytes):
        shown = value if truncate_length is None else value[:truncate_length]
        text = ''.join(chr(c) for c in shown)
        return text + '...' if len(shown) < len(value) else text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, _SEQUENCE_TYPES):
        container = tuple if isinstance(value, tuple) else list
        if no_arr and field_type is not None:
            return abbreviate_array(value, field_type)
        if truncate_length is not None and len(value) > truncate_length:
            return container([convert(v) for v in value[:truncate_length]] + ['...'])
        return container([convert(v) for v in value])
    if isinstance(value, dict):
        converted = OrderedDict() if isinstance(value, OrderedDict) else {}
        for key, item in value.items():
            converted[_convert_value(key)] = convert(item)
        return converted
    if isinstance(value, numpy.number | numpy.bool_):
        return value.item()
    if isinstance(value, bool | float | int):
        return value
    return message_to_ordereddict(
        value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str
    )


def message_to_yaml(
    msg: Any,
    *,
    truncate_length: int | None = None,
    no_arr: bool = False,
    no_str: bool = False,
    flow_style: bool = False,
) -> str:
    """Return `msg` as the YAML block `ros2 topic echo` prints (without the `---` line)."""
    return yaml.dump(
        message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str),
        Dumper=_OrderedDumper,
        allow_unicode=True,
        width=sys.maxsize,
        default_flow_style=flow_style,
    )


def message_to_csv(
    msg: Any, *, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False
) -> str:
    """Return every leaf field of `msg` comma-separated, as `ros2 topic echo --csv` prints."""

    def to_text(value: Any, field_type: Any = None) -> str:
        if isinstance(value, _SEQUENCE_TYPES):
            if no_arr and field_type is not None:
                return abbreviate_array(value, field_type)
            parts = []
            for index, item in enumerate(value):
                if truncate_length is not None and index >= truncate_length:
                    parts.append('...')
                    break
                parts.append(to_text(item))
            return ','.join(parts)
        if isinstance(value, bool | bytes | float | int | str | numpy.number):
            if no_str and isinstance(value, str):
                return f'<string length: <{len(value)}>>'
            if (
                isinstance(value, bytes | str)
                and truncate_length is not None
                and len(value) > truncate_length
            ):
                value = value[:truncate_length] + (b'...' if isinstance(value, bytes) else '...')
            return str(value)
        return message_to_csv(value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)

    return ','.join(
        to_text(getattr(msg, name), field_type)
        for name, field_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True)
    )


def _class_of_namespaced_type(namespaced_type: idl.NamespacedType) -> Any:
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def set_message_fields(
    msg: Any,
    values: dict,
    *,
    expand_header_auto: bool = False,
    expand_time_now: bool = False,
) -> list[Callable[[Any], None]]:
    """Fill `msg` from a dict of field values (nested dicts for nested messages).

    With `expand_header_auto` a Header given as 'auto', and with `expand_time_now` a Time given
    as 'now', is left to the caller: the returned setters take a builtin_interfaces/Time.
    Raises FieldError naming the dotted field path and the reason.
    """
    setters: list[Callable[[Any], None]] = []
    _set_fields(msg, values, '', setters, expand_header_auto, expand_time_now)
    return setters


def _set_fields(
    msg: Any,
    values: Any,
    path: str,
    setters: list[Callable[[Any], None]],
    expand_header_auto: bool,
    expand_time_now: bool,
) -> None:
    if not isinstance(values, dict):
        raise FieldError(
            path or '<message>',
            f"value '{values}' is expected to be a dictionary but is a {type(values).__name__}",
        )
    slot_types = dict(zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True))
    for name, given in values.items():
        field_path = f'{path}.{name}' if path else str(name)
        if name not in slot_types:
            raise FieldError(
                field_path,
                f"'{type(msg).__name__}' has no field '{name}' (fields: {', '.join(slot_types)})",
            )
        current = getattr(msg, name)
        current_type = type(current)
        class_name = f'{current_type.__module__}.{current_type.__name__}'
        if class_name == _HEADER_CLASS and given == 'auto' and expand_header_auto:
            setters.append(partial(setattr, current, 'stamp'))
            continue
        if class_name == _TIME_CLASS and given == 'now' and expand_time_now:
            setters.append(partial(setattr, msg, name))
            continue
        try:
            value = _coerce(current, given)
        except (TypeError, ValueError, OverflowError) as error:
            raise FieldError(field_path, str(error)) from error
        if value is None:
            value = current_type()
            _set_fields(value, given, field_path, setters, expand_header_auto, expand_time_now)
        slot_type = slot_types[name]
        if isinstance(slot_type, idl.AbstractNestedType) and isinstance(
            slot_type.value_type, idl.NamespacedType
        ):
            element_class = _class_of_namespaced_type(slot_type.value_type)
            for index, item in enumerate(value):
                element = element_class()
                _set_fields(
                    element,
                    item,
                    f'{field_path}[{index}]',
                    setters,
                    expand_header_auto,
                    expand_time_now,
                )
                value[index] = element
        try:
            setattr(msg, name, value)
        except (AssertionError, TypeError, ValueError) as error:
            raise FieldError(field_path, str(error) or 'value out of range') from error


def _coerce(current: Any, given: Any) -> Any:
    """Convert `given` to the type of the field's current value; None means 'a nested message'."""
    current_type = type(current)
    if current_type is array.array:
        return array.array(current.typecode, given)
    if current_type is numpy.ndarray:
        return numpy.array(given, dtype=current.dtype)
    if type(given) is current_type:
        return given
    if hasattr(current, 'get_fields_and_field_types'):
        return None
    return current_type(given)
