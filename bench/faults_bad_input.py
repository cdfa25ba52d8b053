"""Fault campaign, section 5 "Bad input" (issue 12): malformed scenarios and bad node parameters.

Run: `source env.sh && python bench/faults_bad_input.py` (prints the rows as the campaign's table)

Why: an operator's typo must be refused before it does anything, with a message that names what
is wrong (the scenario key path, the parameter) and what is allowed, and must change nothing. The
cases are generated, not listed, so a field or a parameter is covered the day it is added:

1. Scenarios. Every key and every leaf of the shipped scenarios and of their resolved form (the
   format's every optional field written out: robot block, all limits, full obstacles, joint
   failures) gets wrong types, NaN, +-inf, an integer too large for a float, out-of-range values
   (from the format's rules: signs, joint indices 0 and 8, reversed limits, list lengths), a
   missing required key and an unknown extra key. Each must raise ScenarioError whose `field` is
   the mutated key path and whose problem states the rule. A few go through `hrm-plan` too.
2. Parameters. Every node is built in-process on the wall clock with its shipped params file
   (what a user's `ros2 run` does), and every parameter it declares is read back through its own
   describe_parameters service; each gets values outside its descriptor (below and above the
   range, NaN and +-inf for floats, a wrong type; any value at all when read-only), set through
   its set_parameters service as `ros2 param set` does. Each must be refused with a reason naming
   the parameter and its range (or type, or read-only), and every value must read back unchanged.
   A joint controller process takes one value of each kind through the `ros2 param set` command
   line.
3. Unknown parameters. Setting an undeclared parameter must be refused on each node, and each
   executable started with unknown parameters (`-p`, a params file) must exit 2 naming them.

rclpy 7.1.6's own reasons for a wrong type ("Wrong parameter type, expected 'Type.DOUBLE' got
'Type.STRING'") and for an undeclared parameter ("Invalid access to undeclared parameter(s): []",
its list emptied by `any()` on a generator) do not name the parameter: every node of the rig is a
hrm_msgs_py.node_main.RigNode, which adds the name, and this campaign checks that it does.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
import yaml
from ament_index_python.packages import get_package_share_directory
from bench_common import SCENARIO_DIR
from fault_rows import FaultRow, fault_table
from rcl_interfaces.msg import Parameter as RosParameter
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, get_parameter_value

from hrm_bringup.domains import claim_domain_id
from hrm_bringup.hosts import LOCALHOST_PROFILE, localhost_dds_environment, profile_file
from hrm_bringup.sim_clock_node import SimClockNode
from hrm_console.console_node import OperatorConsoleNode
from hrm_ground_inspection.ground_inspection_node import GroundInspectionNode
from hrm_joint_sim.central_controller_node import CentralControllerNode
from hrm_joint_sim.joint_controller_node import JointControllerNode
from hrm_msgs_py.bus_monitor_node import BusMonitorNode
from hrm_planner.errors import ScenarioError
from hrm_planner.notebook_node import NotebookPlannerNode
from hrm_planner.scenario import parse_scenario, resolve_scenario

# --- 1. scenarios -------------------------------------------------------------------------------

REQUIRED_KEYS: dict[str, frozenset[str]] = {
    '': frozenset({'name', 'q_initial_deg', 'q_target_deg'}),
    'robot': frozenset({'dh_modified', 'segment_radius_m', 'tool_offset_m'}),
    'robot.dh_modified[]': frozenset({'theta_offset_deg', 'd_m', 'a_m', 'alpha_deg'}),
    'obstacles[]': frozenset({'shape', 'position_m', 'radius_m', 'size_m', 'length_m'}),
    'joint_failures[]': frozenset({'joint', 't_s'}),
}
"""Keys without a default, per mapping (list indices as []; SCENARIO_FORMAT.md and the parser's
docstring). An obstacle's size keys are required for its shape (the only ones it may have)."""
JOINT_MAPS = ('locked_joints_deg', 'joint_limits_deg')
"""Mappings keyed by 1-based joint index: their extra keys are joint indices."""
POSITIVE_NUMBERS = frozenset(
    {'max_joint_speed_deg_s', 'time_limit_s', 'standoff_m', 'mark_radius_m'}
)
NON_NEGATIVE_NUMBERS = frozenset(
    {
        'goal_tolerance_m',
        'goal_joint_tolerance_deg',
        'safety_threshold_m',
        'radius_m',
        'length_m',
        'size_m',
        'segment_radius_m',
        't_s',
    }
)
FREE_NUMBERS = frozenset(
    {
        'q_initial_deg',
        'q_target_deg',
        'position_m',
        'velocity_m_s',
        'rpy_deg',
        'tool_offset_m',
        'theta_offset_deg',
        'd_m',
        'a_m',
        'alpha_deg',
        'mark_points_m',
        *JOINT_MAPS,
    }
)
"""Numbers any finite value of which is well-formed (keyed by the nearest mapping key; a mark
point must also lie on its module's face, which the target object's own check says)."""
JOINT_INDEX_NUMBERS = frozenset({'joint'})
OUT_OF_RANGE_JOINTS = (0, 8)
HUGE_INTEGER = 10**400  # a YAML integer literal no float holds
_RULE_WORDS = re.compile(r'must|needs|valid|required|outside \d|above upper limit')
"""Words with which a ScenarioError problem states the rule (type, range, keys, length)."""
_UNKNOWN_KEY = 'hrm_unknown_key'


@dataclass(frozen=True)
class ScenarioVariant:
    """One malformed scenario: `document` with one change at `field` (its key path)."""

    field: str
    kind: str  # what was done, e.g. 'NaN', 'string for number', 'missing'
    document: dict[str, Any]


@dataclass(frozen=True)
class ParseOutcome:
    """What parse_scenario did with one variant."""

    variant: ScenarioVariant
    refused: bool  # raised ScenarioError (anything else, or no error, is not a refusal)
    named: bool  # ... whose field is the variant's key path and whose problem states the rule
    message: str


@dataclass(frozen=True)
class CliOutcome:
    """What `hrm-plan` did with one variant written as a file."""

    variant: ScenarioVariant
    exit_code: int
    stderr: str
    result: dict[str, Any] | None  # the result file, if one was written
    other_files: bool  # a plot or CSV was written

    @property
    def holds(self) -> bool:
        """Exit 2, the field on stderr, the result a refusal naming it, nothing else written."""
        reason = (self.result or {}).get('reason', '')
        return (
            self.exit_code == 2
            and self.variant.field in self.stderr
            and reason.startswith(f'refused: malformed scenario: {self.variant.field}:')
            and (self.result or {}).get('t_s') == [0.0]
            and not self.other_files
        )


def field_path(path: tuple[str | int, ...]) -> str:
    """The parser's spelling of a key path: `obstacles[0].radius_m`, `joint_limits_deg.3[1]`."""
    text = ''
    for key in path:
        text += f'[{key}]' if isinstance(key, int) else (f'.{key}' if text else str(key))
    return text


def _pattern(path: tuple[str | int, ...]) -> str:
    """`field_path` with list indices as []: the key of REQUIRED_KEYS."""
    return re.sub(r'\[\d+\]', '[]', field_path(path))


def _rule_key(path: tuple[str | int, ...]) -> str:
    """The nearest mapping key above a leaf, joint indices skipped: its range rule's name
    (`size_m` for size_m[2], `joint_limits_deg` for joint_limits_deg.3[0])."""
    return next(key for key in reversed(path) if isinstance(key, str) and not key.isdigit())


def _coverage_key(field: str, kind: str, base: dict[str, Any]) -> tuple[str, str]:
    """What a variant covers: its kind at its field with list indices and joint keys
    generalized, an obstacle's index replaced by its shape (a sphere's radius_m and a
    capsule's are checked apart)."""

    def obstacle_shape(match: re.Match[str]) -> str:
        obstacles = base.get('obstacles')
        index = int(match.group(1))
        entry = obstacles[index] if isinstance(obstacles, list) and index < len(obstacles) else {}
        return f'obstacles[{entry.get("shape", "?") if isinstance(entry, dict) else "?"}]'

    field = re.sub(r'^obstacles\[(\d+)\]', obstacle_shape, field)
    field = re.sub(r'\[\d+\]', '[]', field)
    field = re.sub(r'^(' + '|'.join(JOINT_MAPS) + r')\.[1-7](?=\[|$)', r'\1.<joint>', field)
    return field, kind


def scenario_bases() -> list[tuple[str, dict[str, Any]]]:
    """Each shipped scenario as written, and resolved (every default and optional key out)."""
    bases = []
    for path in sorted(SCENARIO_DIR.glob('*.yaml')):
        raw = yaml.safe_load(path.read_text())
        bases.append((path.stem, raw))
        bases.append((f'{path.stem} (resolved)', resolve_scenario(parse_scenario(raw))))
    return bases


def key_paths(value: Any, path: tuple[str | int, ...] = ()) -> Iterator[tuple[tuple, Any]]:
    """Every key path of a document with its value, containers before their contents."""
    if path:
        yield path, value
    if isinstance(value, dict):
        for key, item in value.items():
            yield from key_paths(item, (*path, key if isinstance(key, str) else str(key)))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from key_paths(item, (*path, i))


def is_number(value: Any) -> bool:
    """An int or float and not a bool (YAML's numbers)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _replacements(path: tuple[str | int, ...], value: Any) -> list[tuple[str, Any]]:
    """(kind, new value) of every malformed value for the node at `path`."""
    rule = _rule_key(path)
    if is_number(value):
        out: list[tuple[str, Any]] = [
            ('string for number', 'abc'),
            ('list for number', [1.0]),
            ('mapping for number', {'value': 1.0}),
            ('bool for number', True),
            ('NaN', math.nan),
            ('+inf', math.inf),
            ('-inf', -math.inf),
            ('integer beyond float', HUGE_INTEGER),
        ]
        if rule in POSITIVE_NUMBERS:
            out += [('zero', 0.0), ('negative', -1.0)]
        elif rule in NON_NEGATIVE_NUMBERS:
            out.append(('negative', -1.0))
        elif rule in JOINT_INDEX_NUMBERS:
            out += [(f'joint {j}', j) for j in OUT_OF_RANGE_JOINTS]
        return out
    if isinstance(value, str):
        out = [
            ('number for string', 1.0),
            ('list for string', ['x']),
            ('mapping for string', {'x': 1}),
        ]
        if rule == 'name':
            out.append(('empty', ''))
        if rule == 'shape':
            out.append(('unknown shape', 'cylinder'))
        return out
    if isinstance(value, list):
        out = [
            ('scalar for list', 1.0),
            ('string for list', 'abc'),
            ('mapping for list', {'x': 1.0}),
        ]
        if value and all(is_number(v) for v in value):
            out += [('one value too many', [*value, 0.0]), ('one value too few', value[:-1])]
            if path[:-1] == ('joint_limits_deg',) and value[0] != value[1]:
                out.append(('limits reversed', [value[1], value[0]]))
        elif path == ('robot', 'dh_modified'):
            out += [
                ('one row too many', [*value, copy.deepcopy(value[0])]),
                ('one row too few', value[:-1]),
            ]
        return out
    if isinstance(value, dict):
        return [
            ('list for mapping', [1.0, 2.0]),
            ('scalar for mapping', 1.0),
            ('string for mapping', 'abc'),
        ]
    return []


def _set(document: dict[str, Any], path: tuple[str | int, ...], value: Any) -> dict[str, Any]:
    out = copy.deepcopy(document)
    parent = out
    for key in path[:-1]:
        parent = parent[_lookup_key(parent, key)]
    parent[_lookup_key(parent, path[-1])] = value
    return out


def _lookup_key(container: Any, key: str | int) -> Any:
    """`key` as it is stored: joint map keys are ints in YAML, strings in a key path."""
    if isinstance(container, dict) and key not in container:
        return next(k for k in container if str(k) == key)
    return key


def _key_variants(
    document: dict[str, Any], path: tuple[str | int, ...], mapping: dict[Any, Any]
) -> list[ScenarioVariant]:
    """Missing required keys and unknown extra keys of the mapping at `path` (() = the top)."""
    where = field_path(path)
    prefix = f'{where}.' if where else ''
    out = []
    if path and path[-1] in JOINT_MAPS:
        entry = next(iter(mapping.values()), None)
        for joint in OUT_OF_RANGE_JOINTS if entry is not None else ():
            extra = {**mapping, joint: copy.deepcopy(entry)}
            out.append(
                ScenarioVariant(f'{prefix}{joint}', f'joint {joint}', _set(document, path, extra))
            )
        return out
    required = REQUIRED_KEYS.get(_pattern(path), frozenset())
    for key in mapping:
        if key in required:
            trimmed = {k: v for k, v in mapping.items() if k != key}
            changed = _set(document, path, trimmed) if path else trimmed
            out.append(ScenarioVariant(f'{prefix}{key}', 'missing', changed))
    extra = {**mapping, _UNKNOWN_KEY: 1.0}
    out.append(
        ScenarioVariant(
            f'{prefix}{_UNKNOWN_KEY}',
            'unknown key',
            _set(document, path, extra) if path else extra,
        )
    )
    return out


def scenario_variants() -> list[ScenarioVariant]:
    """Every malformed variant of every base, one per field and kind over all bases (list
    indices and joint keys generalized: q_initial_deg[0] stands for each of its entries)."""
    seen: set[tuple[str, str]] = set()
    out = []
    for _, base in scenario_bases():

        def add(
            field: str, kind: str, build: Callable[[], dict[str, Any]], base: dict[str, Any] = base
        ) -> None:
            covered = _coverage_key(field, kind, base)
            if covered not in seen:
                seen.add(covered)
                out.append(ScenarioVariant(field, kind, build()))

        for variant in _key_variants(base, (), base):
            add(variant.field, variant.kind, lambda variant=variant: variant.document)
        for path, value in key_paths(base):
            if isinstance(value, dict):
                for variant in _key_variants(base, path, value):
                    add(variant.field, variant.kind, lambda variant=variant: variant.document)
            for kind, new in _replacements(path, value):
                add(
                    field_path(path),
                    kind,
                    lambda path=path, new=new, base=base: _set(base, path, new),
                )
    return out


def unclassified_numbers() -> list[str]:
    """Key paths of numbers no range rule above classifies (a new field: give it one)."""
    known = POSITIVE_NUMBERS | NON_NEGATIVE_NUMBERS | FREE_NUMBERS | JOINT_INDEX_NUMBERS
    return sorted(
        {
            field_path(path)
            for _, base in scenario_bases()
            for path, value in key_paths(base)
            if is_number(value) and _rule_key(path) not in known
        }
    )


def optional_key_deletions() -> list[tuple[str, str]]:
    """(key path, error) of each key outside REQUIRED_KEYS whose removal the parser refuses."""
    out = []
    for _, base in scenario_bases():
        mappings = [((), base)] + [(p, v) for p, v in key_paths(base) if isinstance(v, dict)]
        for path, mapping in mappings:
            if path and path[-1] in JOINT_MAPS:
                continue
            required = REQUIRED_KEYS.get(_pattern(path), frozenset())
            for key in mapping:
                if key in required:
                    continue
                trimmed = {k: v for k, v in mapping.items() if k != key}
                try:
                    parse_scenario(_set(base, path, trimmed) if path else trimmed)
                except ScenarioError as error:
                    out.append((field_path((*path, key)), str(error)))
    return out


def parse_outcome(variant: ScenarioVariant) -> ParseOutcome:
    """Parse one variant: refused, and named, or not."""
    try:
        parse_scenario(variant.document)
    except ScenarioError as error:
        named = error.field == variant.field and bool(_RULE_WORDS.search(error.problem))
        return ParseOutcome(variant, True, named, str(error))
    except Exception as error:
        return ParseOutcome(variant, False, False, f'{type(error).__name__}: {error}')
    return ParseOutcome(variant, False, False, 'accepted')


def cli_outcome(variant: ScenarioVariant, work_dir: Path) -> CliOutcome:
    """Run `hrm-plan` on one variant written as YAML, with --plot and --csv asked for."""
    directory = Path(tempfile.mkdtemp(prefix='variant_', dir=work_dir))
    scenario = directory / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump(variant.document))
    out, plot, csv = directory / 'result.json', directory / 'fig.png', directory / 'traj.csv'
    done = subprocess.run(
        [
            sys.executable,
            '-m',
            'hrm_planner.cli',
            str(scenario),
            '--out',
            str(out),
            '--plot',
            str(plot),
            '--csv',
            str(csv),
            '--quiet',
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    result = json.loads(out.read_text()) if out.is_file() else None
    return CliOutcome(
        variant, done.returncode, done.stderr.strip(), result, plot.exists() or csv.exists()
    )


CLI_VARIANTS = (
    ('NaN', 'q_target_deg['),
    ('integer beyond float', 'q_initial_deg['),
    ('negative', 'time_limit_s'),
    ('missing', 'q_target_deg'),
)
"""(kind, field prefix) of the variants run through `hrm-plan`: one of each kind of damage a
YAML file can hold (NaN, an integer no float holds, a value out of range, a missing key)."""


def cli_variants(variants: list[ScenarioVariant]) -> list[ScenarioVariant]:
    """The first variant of each of CLI_VARIANTS."""
    return [
        next(v for v in variants if v.kind == kind and v.field.startswith(prefix))
        for kind, prefix in CLI_VARIANTS
    ]


# --- 2. and 3. node parameters -----------------------------------------------------------------

UNKNOWN_PARAMETER = 'hrm_no_such_parameter'
UNKNOWN_FILE_PARAMETER = 'hrm_no_such_file_parameter'
SERVICE_TIMEOUT_S = 10.0
START_TIMEOUT_S = 60.0
WALL_CLOCK = ('-p', 'use_sim_time:=false')  # last on the line: it wins over the params file


@dataclass(frozen=True)
class NodeUnderTest:
    """One executable of the rig, started as the rig starts it but on the wall clock."""

    label: str
    package: str
    executable: str
    factory: Callable[..., Node]  # (context=...) -> the node, for the in-process checks
    ros_args: tuple[str, ...] = ()  # what the rig passes beside the params file
    command: tuple[str, ...] = ()  # arguments before --ros-args (the console's command)

    def params_file(self) -> Path | None:
        """The params file the package ships for this executable, if any."""
        path = (
            Path(get_package_share_directory(self.package)) / 'config' / f'{self.executable}.yaml'
        )
        return path if path.is_file() else None

    def arguments(self, *extra: str) -> list[str]:
        """`--ros-args` and what follows: params file, the rig's arguments, `extra`, wall clock."""
        params = self.params_file()
        return [
            '--ros-args',
            *(('--params-file', str(params)) if params else ()),
            *self.ros_args,
            *extra,
            *WALL_CLOCK,
        ]

    def command_line(self, *extra: str) -> list[str]:
        """`ros2 run <package> <executable> ... --ros-args ...` as a user types it."""
        return [
            'ros2',
            'run',
            self.package,
            self.executable,
            *self.command,
            *self.arguments(*extra),
        ]


NODES = (
    NodeUnderTest(
        'joint_controller',
        'hrm_joint_sim',
        'joint_controller',
        lambda **kw: JointControllerNode(3, **kw),
        ('-p', 'joint_index:=3'),
    ),
    NodeUnderTest(
        'central_controller', 'hrm_joint_sim', 'central_controller', CentralControllerNode
    ),
    NodeUnderTest(
        'ground_inspection',
        'hrm_ground_inspection',
        'ground_inspection',
        GroundInspectionNode,
        ('-p', "bag_path:=''"),
    ),
    NodeUnderTest(
        'bus_monitor', 'hrm_msgs_py', 'bus_monitor', BusMonitorNode, ('-p', 'print_lines:=false')
    ),
    NodeUnderTest('notebook_planner', 'hrm_planner', 'notebook_planner', NotebookPlannerNode),
    NodeUnderTest('sim_clock', 'hrm_bringup', 'sim_clock', SimClockNode),
    NodeUnderTest(
        'console',
        'hrm_console',
        'console',
        lambda **kw: OperatorConsoleNode(bytes(32), **kw),
        (),
        ('--timeout', '5', 'status'),
    ),
)
"""Every executable that makes a node (hrm_bringup.graph's and the operator console)."""


@dataclass(frozen=True)
class ParameterCase:
    """One bad value for one parameter, and what its refusal must say beside the name."""

    parameter: str
    kind: str  # 'below range', 'NaN', 'wrong type', 'read-only', ...
    text: str  # the value as typed after `ros2 param set <node> <parameter>`
    value: ParameterValue
    rule: tuple[str, ...]  # words the reason must hold ('read-only', the expected type)
    bounds: tuple[float, float] | None  # ... or the range, as numbers


@dataclass(frozen=True)
class CaseOutcome:
    """What a node answered to one bad value."""

    case: ParameterCase
    refused: bool
    named: bool  # the reason names the parameter and its range, type or read-only state
    reason: str


@dataclass(frozen=True)
class NodeParameterOutcome:
    """Every bad value of every declared parameter of one node, and the unknown one."""

    label: str
    node_name: str
    parameters: tuple[str, ...]
    cases: tuple[CaseOutcome, ...]
    changed: tuple[str, ...]  # parameters whose value read back differs from before
    unknown: CaseOutcome  # setting UNKNOWN_PARAMETER
    unknown_listed: bool  # ... which list_parameters shows afterwards


def _yaml_text(value: float | int) -> str:
    """A number as `ros2 param set` reads it back to the same type (YAML 1.1 reads 1e-06 as a
    string: its float needs a point in the mantissa)."""
    text = repr(value)
    if isinstance(value, float) and 'e' in text and '.' not in text.split('e')[0]:
        mantissa, exponent = text.split('e')
        text = f'{mantissa}.0e{exponent}'
    return text


def _outside(low: float, high: float, integer: bool) -> list[tuple[str, str]]:
    below, above = low - max(1.0, abs(low)), high + max(1.0, abs(high))
    if integer:
        return [('below range', str(int(below))), ('above range', str(int(above)))]
    return [('below range', _yaml_text(below)), ('above range', _yaml_text(above))]


_WRONG_TYPES = {
    ParameterType.PARAMETER_BOOL: ('abc', '2'),
    ParameterType.PARAMETER_INTEGER: ('1.5', 'abc'),
    ParameterType.PARAMETER_DOUBLE: ('abc',),
    ParameterType.PARAMETER_STRING: ('1.5', 'true'),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ('1.5', "['a', 'b']"),
    ParameterType.PARAMETER_STRING_ARRAY: ('1.5', '[1, 2]'),
    ParameterType.PARAMETER_INTEGER_ARRAY: ('1.5', '[1.5, 2.5]'),
    ParameterType.PARAMETER_BOOL_ARRAY: ('1.5', '[1, 2]'),
}
"""Texts whose YAML type is not the parameter's (a typo, a unit slip)."""


def parameter_cases(
    descriptor: ParameterDescriptor, current: ParameterValue
) -> list[ParameterCase]:
    """Bad values for one declared parameter, from its descriptor: outside its range, NaN and
    +-inf for a float (a NaN in a float array), a wrong type; and when it is read-only, its own
    current value too (any value must be refused). The descriptor cannot hold the allowed set
    of a string: a string's bad values are its wrong types."""
    kind = descriptor.type
    texts: list[tuple[str, str]] = []
    for ranges, integer in (
        (descriptor.floating_point_range, False),
        (descriptor.integer_range, True),
    ):
        if ranges:
            texts += _outside(ranges[0].from_value, ranges[0].to_value, integer)
    if kind == ParameterType.PARAMETER_DOUBLE:
        texts += [('NaN', '.nan'), ('+inf', '.inf'), ('-inf', '-.inf')]
    if kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        texts.append(('NaN in array', '[.nan, 0.0]'))
    texts += [('wrong type', text) for text in _WRONG_TYPES.get(kind, ())]
    values = [(k, t, get_parameter_value(string_value=t)) for k, t in texts]
    if descriptor.read_only:
        shown = Parameter.from_parameter_msg(RosParameter(name='', value=current)).value
        values.append(('read-only', repr(shown), current))
    out = []
    for case_kind, text, value in values:
        bounds = None
        if descriptor.read_only:
            rule: tuple[str, ...] = ('read-only',)
        elif value.type != kind:
            rule = (Parameter.Type(kind).name,)
        else:
            rule = ()
            ranges = descriptor.floating_point_range or descriptor.integer_range
            if ranges:
                bounds = (float(ranges[0].from_value), float(ranges[0].to_value))
        out.append(ParameterCase(descriptor.name, case_kind, text, value, rule, bounds))
    return out


_NUMBER = re.compile(r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?')


def names_parameter_and_rule(case: ParameterCase, reason: str) -> bool:
    """The refusal names the parameter and what it allows (read-only, type, both bounds)."""
    if case.parameter not in reason:
        return False
    if any(word.lower() not in reason.lower() for word in case.rule):
        return False
    if case.bounds is not None:
        numbers = [float(n) for n in _NUMBER.findall(reason.replace(case.parameter, ''))]
        return all(
            any(math.isclose(n, bound, rel_tol=1e-9, abs_tol=1e-12) for n in numbers)
            for bound in case.bounds
        )
    return True


class ParameterServices:
    """A node's own parameter services, called from a probe node on one executor (what
    `ros2 param` does, without the process)."""

    def __init__(self, probe: Node, executor: Executor, target: str) -> None:
        self._probe, self._executor, self.target = probe, executor, target

    def _call(self, service_type: Any, service: str, request: Any) -> Any:
        client = self._probe.create_client(service_type, f'{self.target}/{service}')
        try:
            if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
                raise RuntimeError(f'no {self.target}/{service} service')
            future = client.call_async(request)
            self._executor.spin_until_future_complete(future, timeout_sec=SERVICE_TIMEOUT_S)
            if not future.done() or future.result() is None:
                raise RuntimeError(f'{self.target}/{service} did not answer')
            return future.result()
        finally:
            self._probe.destroy_client(client)

    def names(self) -> list[str]:
        return sorted(
            self._call(ListParameters, 'list_parameters', ListParameters.Request()).result.names
        )

    def describe(self, names: list[str]) -> list[ParameterDescriptor]:
        return list(
            self._call(
                DescribeParameters, 'describe_parameters', DescribeParameters.Request(names=names)
            ).descriptors
        )

    def get(self, names: list[str]) -> list[ParameterValue]:
        return list(
            self._call(GetParameters, 'get_parameters', GetParameters.Request(names=names)).values
        )

    def set(self, parameters: list[RosParameter]) -> list[Any]:
        """One SetParameters request: each parameter is set (or refused) on its own."""
        return list(
            self._call(
                SetParameters, 'set_parameters', SetParameters.Request(parameters=parameters)
            ).results
        )


@contextmanager
def private_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID no other run on this machine holds, for as long as the block runs."""
    domain_id, lock = claim_domain_id()
    try:
        yield domain_id
    finally:
        lock.close()


def process_environment(domain_id: int) -> dict[str, str]:
    """The environment of a process of this campaign: its domain, discovery on this machine."""
    return {
        **os.environ,
        'ROS_DOMAIN_ID': str(domain_id),
        **localhost_dds_environment(profile_file(LOCALHOST_PROFILE)),
    }


@contextmanager
def node_in_process(spec: NodeUnderTest, domain_id: int) -> Iterator[ParameterServices]:
    """The node built in its own context with its start-up arguments, and a probe beside it."""
    context = Context()
    rclpy.init(context=context, args=spec.arguments(), domain_id=domain_id)
    executor = SingleThreadedExecutor(context=context)
    nodes: list[Node] = []
    try:
        nodes.append(spec.factory(context=context))
        nodes.append(Node('hrm_bad_input_probe', context=context))
        for node in nodes:
            executor.add_node(node)
        yield ParameterServices(nodes[1], executor, nodes[0].get_fully_qualified_name())
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def _unknown_case() -> ParameterCase:
    """UNKNOWN_PARAMETER := 1: its refusal must name it."""
    return ParameterCase(
        UNKNOWN_PARAMETER, 'undeclared', '1', get_parameter_value(string_value='1'), (), None
    )


def _differs(before: ParameterValue, after: ParameterValue) -> bool:
    return (
        Parameter.from_parameter_msg(RosParameter(name='', value=before)).value
        != Parameter.from_parameter_msg(RosParameter(name='', value=after)).value
    )


def node_parameter_outcome(spec: NodeUnderTest, domain_id: int) -> NodeParameterOutcome:
    """Set every bad value of every parameter of one in-process node, then the unknown one."""
    with node_in_process(spec, domain_id) as services:
        names = services.names()
        descriptors = services.describe(names)
        before = services.get(names)
        cases = [
            case
            for descriptor, value in zip(descriptors, before, strict=True)
            for case in parameter_cases(descriptor, value)
        ]
        results = services.set([RosParameter(name=c.parameter, value=c.value) for c in cases])
        after = services.get(names)
        unknown_case = _unknown_case()
        unknown_result = services.set(
            [RosParameter(name=UNKNOWN_PARAMETER, value=unknown_case.value)]
        )[0]
        listed = UNKNOWN_PARAMETER in services.names()
        target = services.target
    outcomes = tuple(
        CaseOutcome(
            c,
            not r.successful,
            not r.successful and names_parameter_and_rule(c, r.reason),
            r.reason,
        )
        for c, r in zip(cases, results, strict=True)
    )
    changed = tuple(n for n, b, a in zip(names, before, after, strict=True) if _differs(b, a))
    unknown = CaseOutcome(
        unknown_case,
        not unknown_result.successful,
        UNKNOWN_PARAMETER in unknown_result.reason,
        unknown_result.reason,
    )
    return NodeParameterOutcome(
        spec.label, target, tuple(names), outcomes, changed, unknown, listed
    )


@dataclass(frozen=True)
class StartOutcome:
    """One executable started with an unknown parameter by `-p` and another in its params file."""

    label: str
    exit_code: int | None  # None: still running at START_TIMEOUT_S (killed)
    stderr: str

    @property
    def refused(self) -> bool:
        return self.exit_code == 2

    def names(self, parameter: str) -> bool:
        return parameter in self.stderr


@dataclass(frozen=True)
class CliSetOutcome:
    """`ros2 param set` of one bad value on a node running as a process."""

    case: ParameterCase
    exit_code: int
    stderr: str
    changed: bool  # the value read back differs from before

    @property
    def refused(self) -> bool:
        return self.exit_code != 0 and 'Setting parameter failed' in self.stderr

    @property
    def named(self) -> bool:
        return self.refused and names_parameter_and_rule(self.case, self.stderr)


def _finish(
    processes: list[subprocess.Popen[str]], timeout_s: float
) -> list[tuple[int | None, str]]:
    """Wait for every process (killing its group after `timeout_s`): (exit code, stderr)."""
    deadline = time.monotonic() + timeout_s
    out: list[tuple[int | None, str]] = []
    for process in processes:
        try:
            _, err = process.communicate(timeout=max(0.1, deadline - time.monotonic()))
            out.append((process.returncode, err))
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            _, err = process.communicate()
            out.append((None, err))
    return out


def _spawn(argv: list[str], domain_id: int) -> subprocess.Popen[str]:
    return subprocess.Popen(
        argv,
        env=process_environment(domain_id),
        text=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def startup_outcomes(domain_id: int, work_dir: Path) -> list[StartOutcome]:
    """Every executable started at once, each with UNKNOWN_PARAMETER by `-p` and
    UNKNOWN_FILE_PARAMETER in a params file (its shipped file plus that key); each must exit 2
    naming both."""
    runs = []
    for spec in NODES:
        shipped = spec.params_file()
        document = yaml.safe_load(shipped.read_text()) if shipped else {}
        document.setdefault('/**', {}).setdefault('ros__parameters', {})[
            UNKNOWN_FILE_PARAMETER
        ] = 1.0
        params = work_dir / f'{spec.label}_unknown.yaml'
        params.write_text(yaml.safe_dump(document))
        runs.append(
            spec.command_line('--params-file', str(params), '-p', f'{UNKNOWN_PARAMETER}:=1')
        )
    finished = _finish([_spawn(argv, domain_id) for argv in runs], START_TIMEOUT_S)
    return [
        StartOutcome(spec.label, code, err)
        for spec, (code, err) in zip(NODES, finished, strict=True)
    ]


CLI_KINDS = ('above range', 'NaN', '-inf', 'wrong type', 'read-only')
"""One value of each rule through the command line (each `ros2 param set` is a process that
waits for discovery: seconds on a busy host)."""


def _cli_cases(cases: list[ParameterCase], writable: set[str]) -> list[ParameterCase]:
    """One case of each of CLI_KINDS, a writable parameter's where there is one."""
    picked: dict[str, ParameterCase] = {}
    for case in sorted(cases, key=lambda c: c.parameter not in writable):
        if case.kind in CLI_KINDS:
            picked.setdefault(case.kind, case)
    return [picked[kind] for kind in CLI_KINDS if kind in picked]


def cli_set_outcomes(domain_id: int) -> list[CliSetOutcome]:
    """The joint controller as a process (`ros2 run`, wall clock); one bad value of each of
    CLI_KINDS and the unknown parameter set with `ros2 param set`, all at once; values read
    back through its services."""
    spec = NODES[0]
    node_process = _spawn(spec.command_line(), domain_id)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = SingleThreadedExecutor(context=context)
    probe = Node('hrm_bad_input_cli_probe', context=context)
    executor.add_node(probe)
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        target = '/joint_controller_3'
        while target not in [
            f'{ns.rstrip("/")}/{n}' for n, ns in probe.get_node_names_and_namespaces()
        ]:
            if time.monotonic() > deadline or node_process.poll() is not None:
                raise RuntimeError(f'{target} did not start: {" ".join(spec.command_line())}')
            executor.spin_once(timeout_sec=0.1)
        services = ParameterServices(probe, executor, target)
        names = services.names()
        descriptors = services.describe(names)
        before = services.get(names)
        writable = {d.name for d in descriptors if not d.read_only}
        cases = _cli_cases(
            [c for d, v in zip(descriptors, before, strict=True) for c in parameter_cases(d, v)],
            writable,
        )
        cases.append(_unknown_case())
        setters = [
            _spawn(['ros2', 'param', 'set', target, c.parameter, '--', c.text], domain_id)
            for c in cases
        ]  # '--': a value may begin with '-'
        finished = _finish(setters, START_TIMEOUT_S)
        after = dict(zip(names, services.get(names), strict=True))
        values_before = dict(zip(names, before, strict=True))
    finally:
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
        _finish_node(node_process)
    return [
        CliSetOutcome(
            case,
            -1 if code is None else code,
            err,
            case.parameter in after
            and _differs(values_before[case.parameter], after[case.parameter]),
        )
        for case, (code, err) in zip(cases, finished, strict=True)
    ]


def _finish_node(process: subprocess.Popen[str]) -> None:
    """SIGINT (the node's own shutdown), then SIGKILL of its group if it hangs."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    _finish([process], 10.0)


# --- rows ---------------------------------------------------------------------------------------


def _examples(items: list[str], limit: int = 3) -> str:
    more = f' (+{len(items) - limit} more)' if len(items) > limit else ''
    return '; '.join(items[:limit]) + more


def scenario_row(outcomes: list[ParseOutcome]) -> FaultRow:
    """The parser's row: every variant refused with a ScenarioError naming field and rule."""
    n = len(outcomes)
    refused = sum(o.refused for o in outcomes)
    named = sum(o.named for o in outcomes)
    fields = len({re.sub(r'\[\d+\]', '[]', o.variant.field) for o in outcomes})
    kinds = len({o.variant.kind for o in outcomes})
    bad = [
        f'{o.variant.field} ({o.variant.kind}): {o.message[:80]}' for o in outcomes if not o.named
    ]
    return FaultRow(
        f'scenario: {n} malformed fields',
        f'parse_scenario: {fields} key paths x {kinds} '
        'kinds (wrong type, NaN, +-inf, huge int, range, length, missing, unknown key)',
        'n/a',
        f'ScenarioError names the key path and the rule: {named} of {n}',
        'refused before any planning',
        f'refused {refused} of {n}',
        'n/a',
        refused == n and named == n,
        _examples(bad),
    )


def hrm_plan_row(outcomes: list[CliOutcome]) -> FaultRow:
    """`hrm-plan` on malformed files: exit 2, the field on stderr, only the refusal written."""
    n = len(outcomes)
    good = [o for o in outcomes if o.holds]
    kinds = ', '.join(o.variant.kind for o in outcomes)
    bad = [
        f'{o.variant.field} ({o.variant.kind}): exit {o.exit_code}, '
        f'{o.stderr.splitlines()[-1][:80] if o.stderr else "no stderr"}'
        for o in outcomes
        if not o.holds
    ]
    return FaultRow(
        f'hrm-plan: {n} malformed scenario files ({kinds})',
        'hrm-plan FILE --out --plot --csv',
        'n/a',
        f'stderr names the field: {sum(o.variant.field in o.stderr for o in outcomes)} of {n}',
        'exit 2; the result file is the refusal (t_s [0.0]), no plot, no CSV',
        f'refused {sum(o.exit_code == 2 for o in outcomes)} of {n}',
        'nothing else written',
        len(good) == n,
        _examples(bad),
    )


def parameter_row(outcome: NodeParameterOutcome) -> FaultRow:
    """One node's bad parameter values: refused, named, nothing changed."""
    n = len(outcome.cases)
    refused = sum(c.refused for c in outcome.cases)
    named = sum(c.named for c in outcome.cases)
    p = len(outcome.parameters)
    bad = [
        f'{c.case.parameter} := {c.case.text} ({c.case.kind}): '
        + (f'"{c.reason[:70]}"' if c.refused else 'accepted')
        for c in outcome.cases
        if not c.named
    ]
    if outcome.changed:
        bad.insert(0, f'changed: {", ".join(outcome.changed)}')
    return FaultRow(
        f'{outcome.label}: {p} parameters x bad values ({n})',
        f'set_parameters of {outcome.node_name} (what ros2 param set calls), in-process, '
        'wall clock',
        'n/a',
        f'reason names the parameter and its range/type/read-only: {named} of {n}',
        f'values unchanged: {p - len(outcome.changed)} of {p}',
        f'refused {refused} of {n}',
        'n/a',
        refused == n and named == n and not outcome.changed,
        _examples(bad),
    )


def unknown_parameter_row(outcome: NodeParameterOutcome, start: StartOutcome) -> FaultRow:
    """One node's unknown parameters: refused when set; at start-up (-p and file), exit 2."""
    checks = {
        'set': (
            outcome.unknown.refused and not outcome.unknown_listed,
            outcome.unknown.named,
            f'"{outcome.unknown.reason[:70]}"',
        ),
        '-p': (start.refused, start.names(UNKNOWN_PARAMETER), f'exit {start.exit_code}'),
        'params file': (
            start.refused,
            start.names(UNKNOWN_FILE_PARAMETER),
            f'exit {start.exit_code}',
        ),
    }
    n = len(checks)
    refused = sum(r for r, _, _ in checks.values())
    named = sum(m for _, m, _ in checks.values())
    bad = [
        f'{how}: {shown}' + ('' if r else ' (not refused)') + ('' if m else ' (not named)')
        for how, (r, m, shown) in checks.items()
        if not (r and m)
    ]
    return FaultRow(
        f'{outcome.label}: unknown parameter (set, -p, params file)',
        f'ros2 param set {UNKNOWN_PARAMETER}; ros2 run ... --ros-args --params-file (with '
        f'{UNKNOWN_FILE_PARAMETER}) -p {UNKNOWN_PARAMETER}:=1',
        'n/a',
        f'names it: {named} of {n}',
        'set: refused, not listed; start: exit 2 before spinning',
        f'refused {refused} of {n}',
        'n/a',
        refused == n and named == n,
        _examples(bad),
    )


def cli_set_row(outcomes: list[CliSetOutcome]) -> FaultRow:
    """The real-process row: `ros2 param set` on a running joint controller."""
    n = len(outcomes)
    refused = sum(o.refused for o in outcomes)
    named = sum(o.named for o in outcomes)
    changed = [o.case.parameter for o in outcomes if o.changed]
    bad = [
        f'{o.case.parameter} {o.case.text} ({o.case.kind}): exit {o.exit_code}, '
        f'"{o.stderr.strip()[-70:]}"'
        for o in outcomes
        if not o.named
    ]
    if changed:
        bad.insert(0, f'changed: {", ".join(changed)}')
    return FaultRow(
        f'joint_controller process: {n} bad values by ros2 param set',
        'ros2 run hrm_joint_sim joint_controller; ros2 param set /joint_controller_3 ... '
        f'({", ".join(o.case.kind for o in outcomes)})',
        'n/a',
        f'stderr names the parameter and its range/type: {named} of {n}',
        f'values unchanged: {n - len(changed)} of {n}',
        f'refused {refused} of {n}',
        'n/a',
        refused == n and named == n and not changed,
        _examples(bad),
    )


def bad_input_rows() -> list[FaultRow]:
    """Every row of the bad-input section, measured now (processes in a private domain)."""
    variants = scenario_variants()
    rows = [scenario_row([parse_outcome(v) for v in variants])]
    with (
        tempfile.TemporaryDirectory(prefix='hrm_bad_input_') as work,
        private_domain() as domain_id,
    ):
        work_dir = Path(work)
        rows.append(hrm_plan_row([cli_outcome(v, work_dir) for v in cli_variants(variants)]))
        outcomes = [node_parameter_outcome(spec, domain_id) for spec in NODES]
        rows += [parameter_row(o) for o in outcomes]
        starts = startup_outcomes(domain_id, work_dir)
        rows += [unknown_parameter_row(o, s) for o, s in zip(outcomes, starts, strict=True)]
        rows.append(cli_set_row(cli_set_outcomes(domain_id)))
    return rows


if __name__ == '__main__':
    started = time.monotonic()
    table = fault_table(bad_input_rows())
    print(table)
    print(f'\n({time.monotonic() - started:.1f} s wall)')
