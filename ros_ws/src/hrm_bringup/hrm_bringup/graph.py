"""The rig's node graph as command lines: which nodes, in which order, with which parameters.

Pure Python (no rclpy). Every node starts the way a user starts it,
`ros2 run <pkg> <exe> --ros-args -p use_sim_time:=true --params-file <share>/config/<x>.yaml
-p ...`; the simulated clock first (it is the time source), the notebook last. The parameter file
is passed when the package ships it.

Time is lockstep (hrm_msgs_py.lockstep): every node but the clock runs with use_sim_time and
joins the clock, which waits for all of them (`expected_participants`: the graph's nodes and any
`extra_participants`, such as the demo's console) before simulated time starts, so every run of
a scenario starts from the same instant. The bus controllers decide a no-response from the
1553B timing model; DDS latency never decides anything. `real_time_factor` 0 is unpaced.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from hrm_bringup.process_group import BringupError, ChildSpec
from hrm_msgs_py.topics import JOINT_COUNT
from hrm_planner.parameters import TARGET_SOURCES

PAPER_INITIAL_DEG: tuple[float, ...] = (0.0, -180.0, -136.93, -74.31, 24.57, 0.0, 90.0)
"""The paper's initial configuration (section 3): where the joints start by default."""


@dataclass(frozen=True)
class GraphOptions:
    """What varies between bring-ups."""

    real_time_factor: float = 1.0  # 0: unpaced
    bag_path: str = ''  # '' = no bag
    monitor: bool = True
    initial_positions_rad: tuple[float, ...] = tuple(math.radians(v) for v in PAPER_INITIAL_DEG)
    extra_participants: tuple[str, ...] = ()
    grace_s: float = 2.0
    start_paused: bool = False  # the clock waits for paused:=false (or pause_at_s and resume)
    ros2: str = 'ros2'
    lockstep: bool = True  # False: free-running, every node on the wall clock, no sim clock
    vr: bool = False  # the end camera and the VR overlay (they listen: never lockstep members)
    viewer: bool = False  # the live 3-D viewer's web page on 127.0.0.1 (vr_viewer)
    target_source: str = 'scenario'  # 'vision': the notebook plans from the vision baseline

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.real_time_factor)
            and (self.real_time_factor == 0.0 or 0.01 <= self.real_time_factor <= 100.0)
        ):
            raise BringupError(
                f'real-time factor {self.real_time_factor}: expected 0 (max) or 0.01..100'
            )
        if not (math.isfinite(self.grace_s) and 0.05 <= self.grace_s <= 600.0):
            raise BringupError(f'grace {self.grace_s} s: expected 0.05..600')
        if self.target_source not in TARGET_SOURCES:
            raise BringupError(
                f'target source {self.target_source!r}: expected one of {TARGET_SOURCES}'
            )
        if self.target_source == 'vision' and not self.vr:
            raise BringupError("target source 'vision' needs the VR (the end camera)")
        if len(self.initial_positions_rad) != JOINT_COUNT or not all(
            math.isfinite(q) for q in self.initial_positions_rad
        ):
            raise BringupError(
                f'initial positions need {JOINT_COUNT} finite angles, got '
                f'{self.initial_positions_rad}'
            )


ShareLookup = Callable[[str], Path]
"""Package name -> its share directory (ament_index_python.get_package_share_directory)."""


def _node(
    options: GraphOptions,
    share: ShareLookup,
    package: str,
    executable: str,
    config_name: str,
    name: str,
    parameters: Sequence[str],
    sim_time: bool = True,
) -> ChildSpec:
    argv = [options.ros2, 'run', package, executable, '--ros-args']
    if sim_time and options.lockstep:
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
    """Every node of the rig, in start order (node name = ChildSpec.name); free-running
    (`lockstep` False) without the sim clock."""
    children: list[ChildSpec] = []
    for joint in range(1, JOINT_COUNT + 1):
        children.append(
            _node(
                options,
                share,
                'hrm_joint_sim',
                'joint_controller',
                'joint_controller',
                f'joint_controller_{joint}',
                [
                    f'joint_index:={joint}',
                    f'initial_position_rad:={float(options.initial_positions_rad[joint - 1])!r}',
                ],
            )
        )
    children.append(
        _node(
            options,
            share,
            'hrm_joint_sim',
            'central_controller',
            'central_controller',
            'central_controller',
            [f'initial_positions_rad:={_float_list(options.initial_positions_rad)}'],
        )
    )
    children.append(
        _node(
            options,
            share,
            'hrm_ground_inspection',
            'ground_inspection',
            'ground_inspection',
            'ground_inspection',
            [f'bag_path:={options.bag_path}' if options.bag_path else "bag_path:=''"],
        )
    )
    if options.monitor:
        children.append(
            _node(
                options,
                share,
                'hrm_msgs_py',
                'bus_monitor',
                'bus_monitor',
                'bus_monitor',
                ['print_lines:=false'],
            )
        )
    children.append(
        _node(
            options,
            share,
            'hrm_planner',
            'notebook_planner',
            'notebook_planner',
            'notebook_planner',
            ['target_source:=vision'] if options.target_source == 'vision' else [],
        )
    )
    expected = [child.name for child in children] + list(options.extra_participants)
    if options.vr:
        children.append(
            _node(options, share, 'hrm_vr', 'end_camera', 'end_camera', 'end_camera', [])
        )
        children.append(
            _node(options, share, 'hrm_vr', 'vr_overlay', 'vr_overlay', 'vr_overlay', [])
        )
    if options.target_source == 'vision':
        children.append(
            _node(options, share, 'hrm_vr', 'vision_target', 'vision_target', 'vision_target', [])
        )
    if options.viewer:
        children.append(_node(options, share, 'hrm_vr', 'vr_viewer', 'vr_viewer', 'vr_viewer', []))
    if not options.lockstep:
        return children
    clock = _node(
        options,
        share,
        'hrm_bringup',
        'sim_clock',
        'sim_clock',
        'sim_clock',
        [
            f'real_time_factor:={float(options.real_time_factor)!r}',
            f'grace_s:={float(options.grace_s)!r}',
            f'start_paused:={str(options.start_paused).lower()}',
            f'expected_participants:=[{",".join(expected)}]',
        ],
        sim_time=False,
    )
    return [clock, *children]


def node_names(children: Sequence[ChildSpec]) -> list[str]:
    """Fully qualified node names the graph must show ('/' + name)."""
    return [f'/{child.name}' for child in children]
