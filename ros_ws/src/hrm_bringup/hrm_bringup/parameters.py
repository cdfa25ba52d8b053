"""The parameter table of the lockstep clock node (hrm_msgs_py.parameters). Pure Python."""

from __future__ import annotations

from hrm_bringup.sim_clock import MAX_REAL_TIME_FACTOR
from hrm_msgs_py.node_parameters import diagnostics_period
from hrm_msgs_py.parameters import Param, ParameterTable

SIM_CLOCK = ParameterTable(
    'sim_clock',
    (
        Param(
            'real_time_factor',
            1.0,
            'simulated seconds per wall second (1.0 = wall clock, 0 = unpaced: as fast as the '
            'graph goes); settable at run time',
            0.0,
            MAX_REAL_TIME_FACTOR,
            read_only=False,
        ),
        Param(
            'start_paused',
            False,
            'start with simulated time frozen (set paused:=false to run)',
        ),
        Param(
            'paused',
            False,
            'simulated time frozen; settable at run time',
            read_only=False,
            shipped=False,
            note='starts as start_paused',
        ),
        Param(
            'pause_at_s',
            -1.0,
            'pause before the first instant at or after this simulated time [s] (-1: never); '
            'settable: inject a fault or kill a node at a known instant, then resume',
            -1.0,
            1e9,
            read_only=False,
            shipped=False,
        ),
        Param(
            'grace_s',
            2.0,
            'wall seconds a participant may hold the graph without a report before it is '
            'dropped (dead or hung)',
            0.05,
            600.0,
        ),
        Param(
            'expected_participants',
            ('',),
            'node names that must join before simulated time starts',
            shipped=False,
        ),
        Param(
            'start_settle_s',
            0.3,
            'wall seconds between the last admission before the start and the first instant '
            '(DDS endpoint matching between the participants)',
            0.0,
            10.0,
        ),
        diagnostics_period(),
    ),
    config='sim_clock.yaml',
    header='Lockstep clock parameters (the clock node runs on the wall clock; never set\n'
    'use_sim_time). Generated from hrm_bringup.parameters (tools/parameter_yaml).',
)
