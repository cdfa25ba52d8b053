"""Tests of parameters: the sim clock's table agrees with its shipped YAML and the bring-up."""

from pathlib import Path

from hrm_bringup import parameters
from hrm_bringup.graph import GraphOptions
from hrm_bringup.parameters import SIM_CLOCK
from hrm_msgs_py.parameters import shipped_yaml_mismatches

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/sim_clock.yaml is generated from the table."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []


def test_clock_defaults_are_the_graph_options_defaults():
    """The bring-up starts the clock with the table's defaults unless told otherwise."""
    options = GraphOptions()
    assert SIM_CLOCK['real_time_factor'].default == options.real_time_factor
    assert SIM_CLOCK['grace_s'].default == options.grace_s
    assert SIM_CLOCK['start_paused'].default == options.start_paused
