"""Tests of hrm_bringup.demo: the orchestration refuses a missing scenario before bringing
anything up."""

from __future__ import annotations

from pathlib import Path

from hrm_bringup.demo import main


def test_missing_scenario_is_an_error_naming_it(tmp_path: Path, capsys):
    """--scenario naming no file: exit 1, the path in the message, no outputs."""
    missing = tmp_path / 'missing.yaml'
    assert main(['--out', str(tmp_path / 'out'), '--scenario', str(missing)]) == 1
    assert f'scenario {missing} not found' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


def test_missing_default_scenario_is_an_error(tmp_path: Path, monkeypatch, capsys):
    """Without --scenario and no scenarios/paper_fig4.yaml: an error naming that path, not a
    stand-in run."""
    monkeypatch.setenv('HRM_ROOT', str(tmp_path))
    assert main(['--out', str(tmp_path / 'out')]) == 1
    expected = tmp_path / 'scenarios' / 'paper_fig4.yaml'
    assert f'scenario {expected} not found' in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()


def test_default_scenario_ships():
    """The default scenario is in the repository's scenarios/ (`make demo` runs it)."""
    assert (Path(__file__).resolve().parents[4] / 'scenarios' / 'paper_fig4.yaml').is_file()
