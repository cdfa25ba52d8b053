"""bench/scene_generator.py: the clutter extension leaves existing scenes unchanged."""

import numpy as np

from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import parse_scenario


def test_clutter_keeps_the_scene_and_its_distance(bench_module):
    """n_clutter appends obstacles only, each clear of the straight motion by the margin."""
    generator = bench_module('scene_generator')
    for seed in (0, 7):
        plain = generator.random_scene(seed)
        cluttered = generator.random_scene(seed, n_clutter=40)
        assert generator.random_scene(seed, n_clutter=0) == plain
        assert cluttered['obstacles'][:3] == plain['obstacles']
        assert len(cluttered['obstacles']) == 43
        only_clutter = parse_scenario({**plain, 'obstacles': cluttered['obstacles'][3:]})
        checker = PlanningChecker(only_clutter)
        for f in np.linspace(0.0, 1.0, 11):
            q = only_clutter.q_initial_rad + f * (
                only_clutter.q_target_rad - only_clutter.q_initial_rad
            )
            assert checker.min_clearance_m(q, 0.0) > 0.5 * generator.CLUTTER_CLEARANCE_M
