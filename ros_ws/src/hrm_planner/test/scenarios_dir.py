"""Where the shipped scenarios live, for the tests that run them."""

import os
from pathlib import Path

import yaml

from hrm_planner.scenario import Scenario, parse_scenario

SCENARIOS_DIR = Path(os.environ.get('HRM_ROOT', Path(__file__).resolve().parents[4])) / 'scenarios'


def shipped(name: str) -> dict:
    """A shipped scenario as a mapping."""
    return yaml.safe_load((SCENARIOS_DIR / f'{name}.yaml').read_text())


def shipped_scenario(name: str) -> Scenario:
    """A shipped scenario, parsed."""
    return parse_scenario(shipped(name))
