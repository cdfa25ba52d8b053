"""Tune the peers' settings on seeded random scenes kept apart from the evaluation (issue 10,
target 5: fair peers).

Run: `source env.sh && python bench/tune_peers.py [--seeds N] [--workers W]`

Each peer runs a small grid over its main gains, its barrier/damper influence and stop distances
on the tuning seeds TUNE_SEED_BASE.. (bench_peers evaluates on SEED_BASE.., far below), so the
settings it is compared with were not chosen on the scenes they are judged on. Every trajectory
is scored by the one independent checker (`check_trajectory`, ok = success). A setting ranks by
success rate, then fewer scenes with a collision, then a shorter median duration of its
successes. The winners are copied into `peers.PINK_TUNED` / `peers.NEO_TUNED` by hand.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import math
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from bench_common import markdown_table
from peers import NeoPeer, PeerError, PinkPeer, run_peer
from scene_generator import random_scene

from hrm_planner.scenario import parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

TUNE_SEED_BASE = 5000  # bench_peers evaluates on SEED_BASE=1000..: 4000 scenes apart
PEERS: dict[str, type[PinkPeer] | type[NeoPeer]] = {PinkPeer.name: PinkPeer, NeoPeer.name: NeoPeer}

Grid = Mapping[str, Sequence[float]]
"""Constructor keyword -> the values tried; the grid is their product."""

GRIDS: dict[str, Grid] = {
    # CBF gain (fraction of the barrier's margin the QP may close per step), the barrier's
    # stop distance d_min [m], and the posture task's cost against the tool task
    PinkPeer.name: {
        'barrier_gain': (0.1, 0.3, 1.0),
        'stop_m': (0.005, 0.02),
        'posture_cost': (1.0, 3.0),
    },
    # the velocity dampers' stop and influence distances [m] and their gain [m/s]
    NeoPeer.name: {
        'stop_m': (0.005, 0.02, 0.05),
        'influence_m': (0.15, 0.3),
        'damper_gain': (0.5, 1.0),
    },
}


@dataclass(frozen=True)
class Score:
    """One setting over the tuning scenes."""

    success: float  # fraction of scenes the checker passed
    collisions: int  # scenes with a collision
    median_duration_s: float  # over the successes; inf without any

    @property
    def rank_key(self) -> tuple[float, int, float]:
        """Smaller is better: success first, then collisions, then duration."""
        return (-self.success, self.collisions, self.median_duration_s)


def tuning_seeds(n_seeds: int) -> range:
    """The seeds the tuner runs on."""
    return range(TUNE_SEED_BASE, TUNE_SEED_BASE + n_seeds)


def settings(grid: Grid) -> list[dict[str, float]]:
    """Every combination of the grid's values, in a fixed order."""
    return [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]


def trial(job: tuple[str, dict[str, float], dict[str, Any]]) -> tuple[bool, bool, float]:
    """One peer with one setting on one scene: (checker ok, collision, duration [s])."""
    warnings.simplefilter('ignore')
    peer, setting, data = job
    scenario = parse_scenario(data)
    try:
        run = run_peer(functools.partial(PEERS[peer], **setting), scenario)
        t_s, q_rad = run.t_s, run.q_rad
    except PeerError:  # a peer that cannot model the scene fails it without moving
        t_s, q_rad = [0.0], [list(scenario.q_initial_rad)]
    check = check_trajectory(resolve_scenario(scenario), t_s, q_rad)
    return check.ok, check.collision, check.duration_s


def score(outcomes: Sequence[tuple[bool, bool, float]]) -> Score:
    """Success rate, scenes with collision and median duration of the successes."""
    durations = [d for ok, _, d in outcomes if ok]
    return Score(
        len(durations) / len(outcomes),
        sum(c for _, c, _ in outcomes),
        float(np.median(durations)) if durations else math.inf,
    )


def tune(
    grids: Mapping[str, Grid], seeds: Sequence[int], workers: int = 2
) -> dict[str, list[tuple[dict[str, float], Score]]]:
    """Per peer, its settings with their scores, best first."""
    scenes = [random_scene(seed) for seed in seeds]
    keys = [(peer, setting) for peer, grid in grids.items() for setting in settings(grid)]
    jobs = [(peer, setting, data) for peer, setting in keys for data in scenes]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            outcomes = list(pool.map(trial, jobs))
    else:
        outcomes = [trial(job) for job in jobs]
    ranked: dict[str, list[tuple[dict[str, float], Score]]] = {peer: [] for peer in grids}
    for i, (peer, setting) in enumerate(keys):
        ranked[peer].append((setting, score(outcomes[i * len(scenes) : (i + 1) * len(scenes)])))
    for rows in ranked.values():
        rows.sort(key=lambda row: row[1].rank_key)  # stable: grid order breaks exact ties
    return ranked


def _fmt_setting(setting: Mapping[str, float]) -> str:
    return ', '.join(f'{key}={value:g}' for key, value in setting.items())


def report(
    ranked: Mapping[str, list[tuple[dict[str, float], Score]]], seeds: Sequence[int], wall_s: float
) -> str:
    """One markdown table per peer, best setting first, and the best setting's line."""
    parts = [
        '### Peer tuning',
        '',
        f'{len(seeds)} seeded random 7-DOF scenes, seeds {seeds[0]}..{seeds[-1]} (the '
        f'evaluation uses others), {wall_s:.0f} s wall. Every trajectory scored by '
        '`check_trajectory`; ranked by success, then scenes with collision, then median '
        'duration of the successes.',
    ]
    for peer, rows in ranked.items():
        table = [
            (
                _fmt_setting(setting),
                f'{100 * s.success:.0f}%',
                s.collisions,
                f'{s.median_duration_s:.2f}' if math.isfinite(s.median_duration_s) else '-',
            )
            for setting, s in rows
        ]
        parts += [
            '',
            f'#### {peer}',
            '',
            markdown_table(
                (
                    'setting',
                    'success',
                    'scenes with collision',
                    'duration [s] (median, successes)',
                ),
                table,
            ),
            '',
            f'best {peer}: `dict({_fmt_setting(rows[0][0])})`',
        ]
    return '\n'.join(parts)


def main(argv: list[str]) -> None:
    """Command line entry: tune, print the tables and how long it took."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=20, help='tuning scenes per setting')
    parser.add_argument('--workers', type=int, default=2, help='worker processes')
    args = parser.parse_args(argv)
    seeds = tuning_seeds(args.seeds)
    started = time.perf_counter()
    ranked = tune(GRIDS, seeds, args.workers)
    print(report(ranked, seeds, time.perf_counter() - started))


if __name__ == '__main__':
    main(sys.argv[1:])
