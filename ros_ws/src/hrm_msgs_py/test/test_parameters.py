"""Tests of parameters: strict checks, unknown names refused, the params file text."""

import math
import subprocess
import sys

import pytest
import yaml

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.link_faults import LinkFaultConfig
from hrm_msgs_py.node_parameters import LINK_FAULT_FRACTIONS, link_fault_params
from hrm_msgs_py.parameters import (
    Param,
    ParameterTable,
    UnknownParameterError,
    strict_float,
    strict_int,
    yaml_value,
)

TABLE = ParameterTable(
    'demo',
    (
        Param('period_s', 0.05, 'a period [s]', 0.001, 1.0, note='20 Hz'),
        Param('count', 2, 'a count', 1, 8, read_only=False),
        Param('enabled', False, 'a switch', read_only=False),
        Param('mode', 'a', 'a mode', choices=('a', 'b')),
        Param('angles_rad', (0.0, 1e-06), 'angles [rad]'),
        Param('hidden', '', 'not in the file', shipped=False),
        Param('links', ('a',), 'some links', shipped=False, choices=('a', 'b')),
    ),
    header='A demo table.',
    yaml_extra=(('use_sim_time', True),),
)


@pytest.mark.parametrize(
    ('name', 'value'),
    [
        ('period_s', math.nan),
        ('period_s', 2.0),
        ('period_s', True),
        ('period_s', '0.1'),
        ('count', 2.0),
        ('count', True),
        ('count', 9),
        ('enabled', 1),
        ('mode', 'c'),
        ('angles_rad', (0.0, math.inf)),
        ('angles_rad', 'ab'),
        ('links', ('a', 'c')),
        ('links', ('a', 'a')),
        ('links', ()),
    ],
)
def test_a_bad_value_is_a_config_error_naming_the_parameter(name, value):
    """Wrong type (a bool is no number), out of range, NaN, not a choice (an array of choices:
    unknown, repeated or none), each a ConfigError."""
    with pytest.raises(ConfigError) as raised:
        TABLE.check({name: value})
    assert raised.value.parameter == name and f'parameter {name}=' in str(raised.value)


def test_good_values_pass_and_arrays_become_tuples():
    """Valid values come back as they are (an int for a float row as a float)."""
    assert TABLE.check({'period_s': 1, 'count': 8, 'angles_rad': [1, 2.5]}) == {
        'period_s': 1.0,
        'count': 8,
        'angles_rad': (1.0, 2.5),
    }


def test_an_unknown_name_is_refused_listing_the_known_ones():
    """A name the table does not hold is an UnknownParameterError listing the declared ones."""
    with pytest.raises(UnknownParameterError, match='declares: angles_rad, count, enabled'):
        TABLE.check({'periods': 0.1})


def test_strict_helpers_refuse_bools_and_out_of_range():
    """strict_int refuses bools and floats; strict_float refuses NaN and bools."""
    assert strict_int('n', 3, 1, 3) == 3 and strict_float('x', 2, 0.0, 2.0) == 2.0
    for bad in (True, 3.0, 4):
        with pytest.raises(ConfigError):
            strict_int('n', bad, 1, 3)
    for bad in (False, math.nan, -1.0):
        with pytest.raises(ConfigError):
            strict_float('x', bad, 0.0, 2.0)


def test_a_row_with_a_bad_default_or_no_range_is_refused():
    """The table itself is checked: defaults pass their row, numbers need a range."""
    with pytest.raises(ConfigError):
        Param('x', 5.0, 'out of its range', 0.0, 1.0)
    with pytest.raises(ConfigError):
        Param('x', 5.0, 'no range')


def test_yaml_text_reads_back_as_the_shipped_defaults():
    """The generated file parses to the shipped rows' defaults, with comments and header."""
    text = TABLE.yaml_text()
    assert text.startswith('# A demo table.\n/**:\n  ros__parameters:\n')
    assert '    # a period [s] (0.001 .. 1, read-only); 20 Hz\n    period_s: 0.05\n' in text
    parsed = yaml.safe_load(text)['/**']['ros__parameters']
    assert parsed == {
        'use_sim_time': True,
        'period_s': 0.05,
        'count': 2,
        'enabled': False,
        'mode': 'a',
        'angles_rad': [0.0, 1e-06],
    }


def test_yaml_values_keep_their_type():
    """Floats always read back as floats (1e-06 needs a dot for YAML 1.1), strings quoted."""
    for value in (1e-06, 2.0**-20, 0.1, -4.71238898038469, 1e9):
        assert yaml.safe_load(yaml_value(value)) == value
    assert yaml.safe_load(yaml_value("it's")) == "it's" and yaml_value('') == "''"
    assert ParameterTable('none', ()).yaml_text() == '/**:\n  ros__parameters: {}\n'


def test_parameters_module_does_not_import_rclpy():
    """The tables and their checks are pure Python."""
    code = 'import hrm_msgs_py.parameters, sys; assert "rclpy" not in sys.modules'
    assert subprocess.run([sys.executable, '-c', code], timeout=60).returncode == 0


def test_link_fault_rows_default_to_no_faults():
    """The link fault rows default to LinkFaultConfig's (no fault, seed 0) and name the links."""
    config = LinkFaultConfig()
    rows = {p.name: p for p in link_fault_params(('/a', '/b'))}
    for name, (field, _what, high) in LINK_FAULT_FRACTIONS.items():
        assert rows[name].default == getattr(config, field) and rows[name].high == high
    assert rows['link_fault_seed'].default == config.seed
    assert '(/a, /b)' in rows['link_fault_links'].description
