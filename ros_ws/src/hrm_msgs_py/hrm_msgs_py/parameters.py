"""Node parameters written once: one table per node gives its declarations, checks and YAML.

Each row (`Param`) is a parameter: name, default (whose type is the parameter's type), range,
description, read-only, and whether the package's shipped params file sets it. From the table
come the ParameterDescriptors and declarations (hrm_msgs_py.ros_parameters, the thin rclpy
side), the strict checks of a value (`Param.check`: the type, with a bool never an integer, the
range, no NaN, one of `choices`; `ParameterTable.check` also refuses an unknown name) and the
text of the shipped `config/<node>.yaml` (`ParameterTable.yaml_text`): a package test compares
the shipped file with it, so the YAML, the descriptors and the checks cannot drift apart.

Pure Python (no rclpy).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hrm_msgs_py.errors import ConfigError

Value = bool | int | float | str | tuple[float, ...] | tuple[str, ...]
"""A parameter value as the tables hold it (a ROS array parameter is a tuple)."""
YAML_COLUMNS = 99


class UnknownParameterError(ConfigError):
    """A parameter name the node does not declare (a start-up `-p`, a params file, a lookup)."""


def strict_int(name: str, value: object, low: int, high: int) -> int:
    """`value` when it is an int (not a bool) in [low, high], else ConfigError naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(name, value, f'an integer in [{low}, {high}]')
    return value


def strict_float(name: str, value: object, low: float, high: float) -> float:
    """`value` as a float when it is a finite number (not a bool) in [low, high]."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or not low <= value <= high
    ):
        raise ConfigError(name, value, f'a number in [{low}, {high}]')
    return float(value)


@dataclass(frozen=True)
class Param:
    """One parameter of a node: what `ros2 param describe` shows and what the YAML sets."""

    name: str
    default: Value
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    shipped: bool = True
    """Set in the package's shipped params file (False: a per-run or per-process value)."""
    choices: tuple[str, ...] = ()
    """The values a string parameter may take, or the items a string array may hold, each at
    most once (empty: any string)."""
    note: str = ''
    """A remark for the YAML comment only (units in other words, where the value comes from)."""

    def __post_init__(self) -> None:
        if isinstance(self.default, list):
            object.__setattr__(self, 'default', tuple(self.default))
        if self.kind in ('int', 'float') and (self.low is None or self.high is None):
            raise ConfigError(self.name, (self.low, self.high), 'a range for a number parameter')
        self.check(self.default)

    @property
    def kind(self) -> str:
        """'bool', 'int', 'float', 'str', 'float[]' or 'str[]' (from the default's type)."""
        if isinstance(self.default, tuple):
            return 'str[]' if all(isinstance(v, str) for v in self.default) else 'float[]'
        return type(self.default).__name__

    def check(self, value: object) -> Value:
        """`value` when it is valid for this parameter (arrays as tuples), else ConfigError."""
        kind = self.kind
        if kind == 'bool':
            if not isinstance(value, bool):
                raise ConfigError(self.name, value, 'true or false')
            return value
        if kind == 'int':
            return strict_int(self.name, value, int(self.low), int(self.high))
        if kind == 'float':
            return strict_float(self.name, value, self.low, self.high)
        if kind == 'str':
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                expected = f'one of {list(self.choices)}' if self.choices else 'a string'
                raise ConfigError(self.name, value, expected)
            return value
        if isinstance(value, str) or not hasattr(value, '__iter__'):
            raise ConfigError(self.name, value, f'a list ({kind})')
        items = tuple(value)
        if kind == 'str[]':
            if not all(isinstance(v, str) for v in items):
                raise ConfigError(self.name, list(items), 'a list of strings')
            unknown = [v for v in items if v not in self.choices]
            if self.choices and (unknown or not items or len(set(items)) != len(items)):
                raise ConfigError(
                    self.name,
                    list(items),
                    f'a non-empty list without repeats of {list(self.choices)} '
                    f'(unknown: {unknown})',
                )
            return items
        if not all(
            not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            for v in items
        ):
            raise ConfigError(self.name, list(items), 'a list of finite numbers')
        return tuple(float(v) for v in items)

    def yaml_lines(self) -> list[str]:
        """The comment and the `name: value` line of this parameter in a params file."""
        facts = []
        if self.low is not None:
            facts.append(f'{_number(self.low)} .. {_number(self.high)}')
        if self.read_only:
            facts.append('read-only')
        comment = self.description + (f' ({", ".join(facts)})' if facts else '')
        if self.note:
            comment += f'; {self.note}'
        wrapped = textwrap.wrap(comment, YAML_COLUMNS - 6, break_on_hyphens=False)
        return [f'    # {line}' for line in wrapped] + [
            f'    {self.name}: {yaml_value(self.default)}'
        ]


@dataclass(frozen=True)
class ParameterTable:
    """Every parameter of one node, in declaration order, and its shipped params file."""

    node: str
    params: tuple[Param, ...]
    config: str = ''
    """The shipped params file, in the package's config/ ('' when the package ships none)."""
    header: str = ''
    """The comment at the top of the shipped YAML (how to use the file)."""
    yaml_extra: tuple[tuple[str, Value], ...] = ()
    """Parameters the shipped file sets that rclpy declares (use_sim_time)."""
    by_name: dict[str, Param] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name = {p.name: p for p in self.params}
        if len(by_name) != len(self.params):
            raise ConfigError('params', [p.name for p in self.params], 'unique names')
        object.__setattr__(self, 'by_name', by_name)

    def __iter__(self) -> Iterator[Param]:
        return iter(self.params)

    def __getitem__(self, name: str) -> Param:
        try:
            return self.by_name[name]
        except KeyError:
            raise UnknownParameterError(
                name, None, f'a parameter /{self.node} declares: {", ".join(sorted(self.by_name))}'
            ) from None

    def without(self, names: tuple[str, ...]) -> ParameterTable:
        """This table without the rows `names` (rows another helper declares)."""
        return ParameterTable(self.node, tuple(p for p in self.params if p.name not in names))

    def defaults(self) -> dict[str, Value]:
        """Name -> default of every parameter."""
        return {p.name: p.default for p in self.params}

    def check(self, values: Mapping[str, object]) -> dict[str, Value]:
        """Each value checked by its row; a name the table does not hold is refused."""
        return {name: self[name].check(value) for name, value in values.items()}

    def yaml_text(self) -> str:
        """The shipped params file: the header, then each shipped parameter with its comment."""
        lines = [f'# {line}'.rstrip() for line in self.header.splitlines()]
        lines += ['/**:']
        body = [f'    {name}: {yaml_value(value)}' for name, value in self.yaml_extra]
        for param in self.params:
            if param.shipped:
                body += param.yaml_lines()
        lines += ['  ros__parameters:', *body] if body else ['  ros__parameters: {}']
        return '\n'.join(lines) + '\n'


def tables_of(module: object) -> list[ParameterTable]:
    """The parameter tables a module defines (a package's parameters module)."""
    return [v for v in vars(module).values() if isinstance(v, ParameterTable)]


def shipped_yaml_mismatches(module: object, config_dir: Path) -> list[str]:
    """The shipped params files in `config_dir` that differ from their table's text."""
    return [
        f'{config_dir / table.config} differs from {table.node} table: regenerate it with '
        'tools/parameter_yaml'
        for table in tables_of(module)
        if table.config and (config_dir / table.config).read_text() != table.yaml_text()
    ]


def yaml_value(value: Value) -> str:
    """`value` as YAML that both PyYAML and rcl's parser read back as the same typed value."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        mantissa, _, exponent = text.partition('e')
        if '.' not in mantissa:  # 1e-06 is a string to YAML 1.1
            text = f'{mantissa}.0' + (f'e{exponent}' if exponent else '')
        return text
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return '[' + ', '.join(yaml_value(v) for v in value) + ']'


def _number(value: float) -> str:
    return f'{value:g}'
