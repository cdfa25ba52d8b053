"""The rig's node graph as command lines: which nodes, in which order, with which parameters.

Pure Python (no rclpy). Every node starts the way a user starts it,
`ros2 run <pkg> <exe> --ros-args -p use_sim_time:=true --params-file <share>/config/<x>.yaml
-p ...`; the simulated clock first (it is the time source), the notebook last. The parameter file
is passed when the package ships it.

The bus controllers decide a no-response at a deadline in simulated time; at a real-time factor F
that deadline is 1/F as long in wall time, while an answer through DDS between two Python
processes takes about a millisecond of wall time. So the bring-up gives both bus controllers the
longest deadline their frames allow (`bus_response_timeout_s`, a quarter of the 50 ms frame) and
real-time factors above ~5 leave no margin on this 2-core machine. Every node wakes on every
/clock message, so the clock publishes one message per `clock_step_sim_s` (10 ms) of simulated
time: enough for the 12.5 ms deadlines, 5 times fewer wake-ups than the clock's own 2 ms default
at a real-time factor of 1. With 11 Python processes on 2 cores an answer is sometimes late for
several frames in a row; the central controller declares a joint offline (rig FAULT, the task
stops) only after `offline_after_frames` (20, i.e. 1 s) silent frames. A clock message advances
simulated time by at most `CLOCK_MAX_STEPS` steps: a clock publisher that runs late slows
simulated time down (the real-time factor achieved drops) rather than jumping over bus frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from hrm_bringup.process_group import BringupError, ChildSpec

JOINT_COUNT = 7
CLOCK_MAX_STEPS = 2  # largest advance of simulated time per /clock message, in clock steps
PAPER_INITIAL_DEG: tuple[float, ...] = (0.0, -180.0, -136.93, -74.31, 24.57, 0.0, 90.0)
"""The paper's initial configuration (section 3): where the joints start by default."""


@dataclass(frozen=True)
class GraphOptions:
    """What varies between bring-ups."""

    real_time_factor: float = 1.0
    bag_path: str = ''  # '' = no bag
    monitor: bool = True
    initial_positions_rad: tuple[float, ...] = tuple(math.radians(v) for v in PAPER_INITIAL_DEG)
    bus_response_timeout_s: float = 0.0125
    clock_step_sim_s: float = 0.01
    offline_after_frames: int = 20
    ros2: str = 'ros2'

    def __post_init__(self) -> None:
        if not (math.isfinite(self.real_time_factor) and 0.01 <= self.real_time_factor <= 100.0):
            raise BringupError(f'real-time factor {self.real_time_factor}: expected 0.01..100')
        if len(self.initial_positions_rad) != JOINT_COUNT or not all(
                math.isfinite(q) for q in self.initial_positions_rad):
            raise BringupError(f'initial positions need {JOINT_COUNT} finite angles, got '
                               f'{self.initial_positions_rad}')
        if not 1 <= self.offline_after_frames <= 1000:
            raise BringupError(f'offline_after_frames {self.offline_after_frames}: expected '
                               '1..1000')
        if not 1e-4 <= self.clock_step_sim_s <= 0.0125:
            raise BringupError(f'clock step {self.clock_step_sim_s} s: expected 1e-4..0.0125')
        if not 1e-4 <= self.bus_response_timeout_s <= 0.0125:
            raise BringupError(f'bus response timeout {self.bus_response_timeout_s} s: expected '
                               '1e-4..0.0125 (a quarter of the 50 ms minor frame)')


ShareLookup = Callable[[str], Path]
"""Package name -> its share directory (ament_index_python.get_package_share_directory)."""


def _node(options: GraphOptions, share: ShareLookup, package: str, executable: str,
          config_name: str, name: str, parameters: Sequence[str], sim_time: bool = True
          ) -> ChildSpec:
    argv = [options.ros2, 'run', package, executable, '--ros-args']
    if sim_time:
        argv += ['-p', 'use_sim_time:=true']
    config = share(package) / 'config' / f'{config_name}.yaml'
    if config.is_file():
        argv += ['--params-file', str(config)]
    for parameter in parameters:
        argv += ['-p', parameter]
    return ChildSpec(name, tuple(argv))


def _float_list(values: Sequence[float]) -> str:
    return '[' + ','.join(repr(float(v)) for v in values) + ']'


def graph_children(options: GraphOptions, share: ShareLookup) -> list[ChildSpec]:
    """Every node of the rig, in start order (node name = ChildSpec.name)."""
    children = [_node(options, share, 'hrm_bringup', 'sim_clock', 'sim_clock', 'sim_clock',
                      [f'real_time_factor:={float(options.real_time_factor)!r}',
                       f'publish_period_s:={clock_publish_period_s(options)!r}',
                       f'max_step_sim_s:={CLOCK_MAX_STEPS * options.clock_step_sim_s!r}'],
                      sim_time=False)]
    for joint in range(1, JOINT_COUNT + 1):
        children.append(_node(
            options, share, 'hrm_joint_sim', 'joint_controller', 'joint_controller',
            f'joint_controller_{joint}',
            [f'joint_index:={joint}',
             f'initial_position_rad:={float(options.initial_positions_rad[joint - 1])!r}']))
    children.append(_node(options, share, 'hrm_joint_sim', 'central_controller',
                          'central_controller', 'central_controller',
                          [f'initial_positions_rad:={_float_list(options.initial_positions_rad)}',
                           f'response_timeout_s:={options.bus_response_timeout_s!r}',
                           f'offline_after_frames:={options.offline_after_frames}']))
    children.append(_node(options, share, 'hrm_ground_inspection', 'ground_inspection',
                          'ground_inspection', 'ground_inspection',
                          [f'bag_path:={options.bag_path}' if options.bag_path
                           else "bag_path:=''",
                           f'response_timeout_s:={options.bus_response_timeout_s!r}']))
    if options.monitor:
        children.append(_node(options, share, 'hrm_msgs_py', 'bus_monitor', 'bus_monitor',
                              'bus_monitor', ['print_lines:=false']))
    children.append(_node(options, share, 'hrm_planner', 'notebook_planner', 'notebook_planner',
                          'notebook_planner', []))
    return children


def clock_publish_period_s(options: GraphOptions) -> float:
    """Wall period of /clock giving `clock_step_sim_s` of simulated time per message."""
    return min(max(options.clock_step_sim_s / options.real_time_factor, 1e-4), 1.0)


def node_names(children: Sequence[ChildSpec]) -> list[str]:
    """Fully qualified node names the graph must show ('/' + name)."""
    return [f'/{child.name}' for child in children]
