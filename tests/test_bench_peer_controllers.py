"""bench/peers.py: the peers reach an obstacle-free target; the packages never import them."""

import os
import subprocess
import sys

import numpy as np

from hrm_planner.scenario import parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

SHORT = {
    'name': 'short',
    'q_initial_deg': [10, -40, 30, 60, -20, 40, 10],
    'q_target_deg': [20, -30, 40, 50, -10, 50, 20],
    'max_joint_speed_deg_s': 10.0,
    'time_limit_s': 30.0,
    'obstacles': [],
}


def test_each_peer_reaches_a_free_target(bench_module):
    """Both peers, default settings, pass the checker on a short free task: reached, within
    the limits and speeds (NEO's joint-goal stall is fixed, see peers.NeoPeer)."""
    peers = bench_module('peers')
    scenario = parse_scenario(SHORT)
    for make in (peers.PinkPeer, peers.NeoPeer):
        run = peers.run_peer(make, scenario)
        report = check_trajectory(resolve_scenario(scenario), run.t_s, run.q_rad)
        assert len(run.step_time_s) == len(run.t_s)
        assert np.all(np.diff(run.t_s) > 0)
        assert report.speed_violations == 0 and report.joint_limit_violations == 0
        assert report.final_position_error_m <= scenario.goal_tolerance_m, make.name
        assert run.reason == 'reached' and report.ok, (make.name, report.violations)


def test_packages_never_import_the_peers():
    """Loading the planner and its node leaves pink, qpsolvers and roboticstoolbox unloaded."""
    code = (
        'import sys, hrm_planner.runner, hrm_planner.notebook_node, hrm_planner.cli; '
        "bad = [m for m in ('pink', 'qpsolvers', 'roboticstoolbox', 'daqp') "
        'if m in sys.modules]; assert not bad, bad'
    )
    subprocess.run([sys.executable, '-c', code], env=os.environ, check=True, timeout=120)
