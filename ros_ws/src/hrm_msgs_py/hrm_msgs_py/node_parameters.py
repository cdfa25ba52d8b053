"""The parameter rows of hrm_msgs_py's nodes: the bus monitor's table and the link fault rows
every node with an incoming UDP link declares (hrm_msgs_py.parameters). Pure Python."""

from __future__ import annotations

from hrm_msgs_py.link_faults import MAX_REORDER_FRACTION
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.topics import GROUND_BUS_TOPIC, JOINT_BUS_TOPIC

BUS_CHANNEL_TOPICS = {
    **{f'joint_{bus.value}': JOINT_BUS_TOPIC[bus] for bus in Bus},
    **{f'ground_{bus.value}': GROUND_BUS_TOPIC[bus] for bus in Bus},
}
"""Bus monitor channel name -> its bus topic."""


def diagnostics_period(read_only: bool = True) -> Param:
    """The `diagnostics_period_s` row of a node on the rig's clock (simulated with lockstep)."""
    return Param(
        'diagnostics_period_s', 1.0, 'period of /diagnostics [s]', 0.05, 60.0, read_only=read_only
    )


BUS_MONITOR = ParameterTable(
    'bus_monitor',
    (
        Param(
            'channels',
            tuple(BUS_CHANNEL_TOPICS),
            f'bus channels to monitor, of {", ".join(BUS_CHANNEL_TOPICS)}',
            choices=tuple(BUS_CHANNEL_TOPICS),
        ),
        Param(
            'response_timeout_s',
            0.2,
            'time [s] after which an unanswered command is a no-response',
            1e-4,
            10.0,
            read_only=False,
        ),
        diagnostics_period(read_only=False),
        Param('print_lines', True, 'print one line per transfer on stdout', read_only=False),
    ),
)

LINK_FAULT_FRACTIONS: dict[str, tuple[str, str, float]] = {
    'link_fault_loss': ('loss_fraction', 'lost', 1.0),
    'link_fault_duplicate': ('duplicate_fraction', 'delivered twice', 1.0),
    'link_fault_reorder': ('reorder_fraction', 'overtaken by the next one', MAX_REORDER_FRACTION),
    'link_fault_corrupt': ('corrupt_fraction', 'corrupted by 1-3 bit flips', 1.0),
}
"""Fault-rate parameter -> (its LinkFaultConfig field, what it does, its largest value)."""
SEED_PARAMETER = 'link_fault_seed'
LINKS_PARAMETER = 'link_fault_links'
MAX_SEED = 2**31 - 1


def link_fault_params(incoming: tuple[str, ...]) -> tuple[Param, ...]:
    """The link_fault_* rows of a node whose incoming UDP links are `incoming` (all settable at
    run time; see hrm_msgs_py.link_faults_node)."""
    fractions = tuple(
        Param(
            name,
            0.0,
            f'fault injection: fraction of incoming UDP datagrams {what} (0 = none); settable '
            'at run time',
            0.0,
            high,
            read_only=False,
        )
        for name, (_field, what, high) in LINK_FAULT_FRACTIONS.items()
    )
    return (
        *fractions,
        Param(
            SEED_PARAMETER,
            0,
            'fault injection: seed of the draws (the same run, the same faults)',
            0,
            MAX_SEED,
            read_only=False,
        ),
        Param(
            LINKS_PARAMETER,
            ('',),
            "fault injection: incoming UDP topics the faults apply to; [''] = all of this "
            f"node's ({', '.join(incoming)})",
            read_only=False,
        ),
    )


LINK_FAULT_PARAMETERS = (*LINK_FAULT_FRACTIONS, SEED_PARAMETER, LINKS_PARAMETER)
"""The names of the link fault rows."""
