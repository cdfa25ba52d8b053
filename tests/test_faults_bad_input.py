"""Tests of bench/faults_bad_input.py: each kind of bad input of the fault campaign, measured.

Scenarios through the parser and `hrm-plan`; every parameter of every node in-process (the
nodes' own parameter services); unknown parameters at start-up and `ros2 param set` through real
processes, in this worker's ROS_DOMAIN_ID (conftest.py). Each slow measurement runs once.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest


@pytest.fixture(scope='module')
def bad_input(bench_module: Callable[[str], ModuleType]) -> ModuleType:
    """The campaign module."""
    return bench_module('faults_bad_input')


@pytest.fixture(scope='module')
def domain_id() -> int:
    """This worker's private ROS_DOMAIN_ID."""
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture(scope='module')
def variants(bad_input: ModuleType) -> list:
    """Every generated malformed scenario."""
    return bad_input.scenario_variants()


@pytest.fixture(scope='module')
def parameter_outcomes(bad_input: ModuleType, domain_id: int) -> list:
    """Every bad value of every parameter of every node, set in-process."""
    return [bad_input.node_parameter_outcome(spec, domain_id) for spec in bad_input.NODES]


def test_every_malformed_scenario_is_refused_naming_the_key_path_and_the_rule(
    bad_input: ModuleType, variants: list
) -> None:
    """Each of the hundreds of variants raises ScenarioError whose field is the mutated key path
    and whose problem states the rule."""
    outcomes = [bad_input.parse_outcome(v) for v in variants]
    assert len(outcomes) >= 300
    kinds = {o.variant.kind for o in outcomes}
    assert {
        'NaN',
        '+inf',
        '-inf',
        'string for number',
        'list for number',
        'mapping for list',
        'negative',
        'joint 0',
        'joint 8',
        'limits reversed',
        'missing',
        'unknown key',
        'integer beyond float',
    } <= kinds
    failures = [
        f'{o.variant.field} ({o.variant.kind}): {o.message}' for o in outcomes if not o.named
    ]
    assert failures == []
    assert bad_input.scenario_row(outcomes).holds


def test_every_number_leaf_of_every_base_gets_nan(bad_input: ModuleType, variants: list) -> None:
    """The generator reaches every number of the shipped and resolved scenarios (list indices
    and joint keys generalized): each has a NaN variant."""

    def general(field: str) -> str:
        return re.sub(r'\[\d+\]', '[]', re.sub(r'^(\w+_deg)\.\d', r'\1.<joint>', field))

    numbers = {
        general(bad_input.field_path(path))
        for _, base in bad_input.scenario_bases()
        for path, value in bad_input.key_paths(base)
        if bad_input.is_number(value)
    }
    with_nan = {general(v.field) for v in variants if v.kind == 'NaN'}
    assert numbers == with_nan
    assert len(numbers) >= 20


def test_range_rules_and_required_keys_match_the_parser(bad_input: ModuleType) -> None:
    """Every number has a range rule, and every key the tables call optional can go."""
    assert bad_input.unclassified_numbers() == []
    assert bad_input.optional_key_deletions() == []


def test_hrm_plan_refuses_malformed_files_with_exit_2_and_writes_only_the_refusal(
    bad_input: ModuleType, variants: list, tmp_path: Path
) -> None:
    """NaN, a huge integer, a negative time limit, a missing key: exit 2, the field on stderr,
    the result a refusal with t_s [0.0], no plot and no CSV."""
    chosen = bad_input.cli_variants(variants)
    assert len(chosen) == 4
    outcomes = [bad_input.cli_outcome(v, tmp_path) for v in chosen]
    assert [(o.variant.field, o.exit_code, o.holds) for o in outcomes] == [
        (v.field, 2, True) for v in chosen
    ]
    assert bad_input.hrm_plan_row(outcomes).holds


def test_every_node_refuses_every_bad_parameter_value_and_keeps_its_values(
    parameter_outcomes: list,
) -> None:
    """Out of range, NaN, +-inf, wrong type, and any value of a read-only parameter: refused on
    every node, and every value reads back unchanged."""
    assert [o.label for o in parameter_outcomes] == [
        'joint_controller',
        'central_controller',
        'ground_inspection',
        'bus_monitor',
        'notebook_planner',
        'sim_clock',
        'console',
    ]
    for outcome in parameter_outcomes:
        assert len(outcome.parameters) >= 2 and len(outcome.cases) >= 2 * len(outcome.parameters)
        accepted = [(c.case.parameter, c.case.text) for c in outcome.cases if not c.refused]
        assert (outcome.label, accepted, outcome.changed) == (outcome.label, [], ())


def test_every_refusal_names_the_parameter_and_its_rule(parameter_outcomes: list) -> None:
    """Every refused value, the undeclared parameter's too, has a reason naming the parameter
    and what it allows (RigNode adds the name to rclpy's wrong-type and undeclared reasons)."""
    for outcome in parameter_outcomes:
        assert [(c.case.parameter, c.reason) for c in outcome.cases if not c.named] == []
        assert outcome.unknown.named, outcome.unknown.reason


def test_setting_an_undeclared_parameter_is_refused_on_every_node(
    parameter_outcomes: list,
) -> None:
    """No node allows undeclared parameters: setting one is refused and it is not listed."""
    for outcome in parameter_outcomes:
        assert outcome.unknown.refused and not outcome.unknown_listed, outcome.label


def test_every_executable_refuses_to_start_with_unknown_parameters(
    bad_input: ModuleType, domain_id: int, tmp_path: Path, parameter_outcomes: list
) -> None:
    """Each `ros2 run` with an unknown parameter by -p and another in its params file exits 2,
    naming both; its row counts the two starts and the refused set."""
    starts = bad_input.startup_outcomes(domain_id, tmp_path)
    assert [
        (
            s.label,
            s.exit_code,
            s.names(bad_input.UNKNOWN_PARAMETER),
            s.names(bad_input.UNKNOWN_FILE_PARAMETER),
        )
        for s in starts
    ] == [(spec.label, 2, True, True) for spec in bad_input.NODES]
    rows = [
        bad_input.unknown_parameter_row(o, s)
        for o, s in zip(parameter_outcomes, starts, strict=True)
    ]
    assert {row.outcome for row in rows} == {'refused 3 of 3'}
    assert all(
        row.holds == o.unknown.named for row, o in zip(rows, parameter_outcomes, strict=True)
    )


def test_ros2_param_set_on_a_running_node_refuses_bad_values(
    bad_input: ModuleType, domain_id: int
) -> None:
    """`ros2 param set` on a joint controller process: out of range, NaN, -inf, wrong type,
    read-only and undeclared all fail, the range named where rclpy names it, nothing changed."""
    outcomes = bad_input.cli_set_outcomes(domain_id)
    assert [o.case.kind for o in outcomes] == [*bad_input.CLI_KINDS, 'undeclared']
    assert all(o.refused and not o.changed for o in outcomes), [
        (o.case.parameter, o.case.text, o.exit_code, o.stderr) for o in outcomes
    ]
    assert [o.stderr for o in outcomes if not o.named] == []
    assert bad_input.cli_set_row(outcomes).holds


def test_a_parameter_row_holds_only_when_every_value_is_refused_named_and_kept(
    bad_input: ModuleType, parameter_outcomes: list
) -> None:
    """The row's verdict and counts follow its outcome (refused, named, unchanged)."""
    central = parameter_outcomes[1]
    row = bad_input.parameter_row(central)
    n = len(central.cases)
    named = sum(c.named for c in central.cases)
    assert row.outcome == f'refused {n} of {n}'
    assert row.diagnostics.endswith(f'{named} of {n}')
    assert named == n and row.holds
