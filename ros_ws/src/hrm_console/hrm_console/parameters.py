"""The parameter table of the operator console node (hrm_msgs_py.parameters). Pure Python.

The console is a command-line client: its behaviour is set by its arguments; the node only has
the heartbeat period and the link fault rows of its incoming link.
"""

from __future__ import annotations

from hrm_msgs_py.node_parameters import link_fault_params
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.topics import UDP_NOTEBOOK_TO_CONSOLE

INCOMING_LINKS = (UDP_NOTEBOOK_TO_CONSOLE,)

OPERATOR_CONSOLE = ParameterTable(
    'operator_console',
    (
        Param(
            'heartbeat_period_s',
            0.25,
            'period of HEARTBEAT to the notebook while `console run` follows its task [s, sim '
            'time with use_sim_time]; 0: none (no deadman)',
            0.0,
            10.0,
        ),
        *link_fault_params(INCOMING_LINKS),
    ),
    config='console.yaml',
    header='Parameters of the operator console node (/operator_console). The console is a\n'
    'command-line client: its behaviour is set by its arguments (console --help); the node\n'
    'itself only needs the simulated clock when the graph runs on one:\n'
    '  ros2 run hrm_console console run SCENARIO.yaml --ros-args --params-file <this file>\n'
    'Generated from hrm_console.parameters (tools/parameter_yaml).',
    yaml_extra=(('use_sim_time', True),),
)
