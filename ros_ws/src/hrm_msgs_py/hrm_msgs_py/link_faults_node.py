"""The link fault injection parameters of a node that receives UDP links (console, notebook,
ground inspection): declared, validated and applied in this one place.

Parameters (all settable at run time with `ros2 param set`):

- `link_fault_loss`, `link_fault_duplicate`, `link_fault_reorder`, `link_fault_corrupt`: the
  fraction [0, 1] of the incoming datagrams hit by that fault (default 0: none; reorder at most
  0.5: every other datagram overtaken by its successor);
- `link_fault_seed`: seed of the fault draws (with the link's name, see link_faults);
- `link_fault_links`: the incoming UDP topics the rates apply to; [''] (the default) = every
  incoming UDP link of the node (an empty list is not a typed ROS parameter value).

The node subscribes each incoming link through NodeTime with `wrap(topic, callback)`: the
injection then sits inside the tracked path, after the lockstep has placed the datagram in
simulated time by its own stamp and counts it as processed, whatever the injector does with it
(a network corrupts bytes, not delivery times, and a dropped datagram must still be counted or
the clock would wait for it forever). A recorder's own subscription is not wrapped: it records
the link as it was sent. `diagnostics()` gives the per-link counts for the node's /diagnostics.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import UInt8MultiArray

from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.link_faults import LinkFaultConfig, LinkFaultInjector
from hrm_msgs_py.node_parameters import (
    LINK_FAULT_FRACTIONS,
    LINK_FAULT_PARAMETERS,
    LINKS_PARAMETER,
    SEED_PARAMETER,
    link_fault_params,
)
from hrm_msgs_py.parameters import ParameterTable
from hrm_msgs_py.ros_parameters import check_changes, current_values, declare


def link_fault_configs(
    values: Mapping[str, object], incoming: tuple[str, ...]
) -> dict[str, LinkFaultConfig]:
    """The config of each incoming link from the parameter values (ConfigError names a bad
    parameter): the rates on the selected links, none on the others (same seed)."""
    selected = [str(topic) for topic in values[LINKS_PARAMETER] or () if topic]
    unknown = [topic for topic in selected if topic not in incoming]
    if unknown:
        raise ConfigError(
            LINKS_PARAMETER,
            selected,
            f"incoming UDP topics of this node ({', '.join(incoming)}) or [''] "
            f'for all; unknown: {unknown}',
        )
    field_to_parameter = {field: name for name, (field, _, _) in LINK_FAULT_FRACTIONS.items()}
    try:
        faults = LinkFaultConfig(
            **{field: values[name] for name, (field, _, _) in LINK_FAULT_FRACTIONS.items()},
            seed=values[SEED_PARAMETER],
        )
    except ConfigError as error:
        name = field_to_parameter.get(error.parameter, SEED_PARAMETER)
        raise ConfigError(name, error.value, error.expected) from None
    none = LinkFaultConfig(seed=faults.seed)
    return {topic: faults if not selected or topic in selected else none for topic in incoming}


class LinkFaultParameters:
    """Declares the link_fault_* parameters on `node` and injects faults on its incoming UDP
    links (see the module docstring)."""

    def __init__(self, node: Node, incoming: tuple[str, ...]) -> None:
        self._node = node
        self.incoming = incoming
        self.injectors = {topic: LinkFaultInjector(topic) for topic in incoming}
        self.table = ParameterTable(node.get_name(), link_fault_params(incoming))
        declare(node, self.table)
        self._configure(self._values())
        node.add_on_set_parameters_callback(self._on_set_parameters)
        node.add_post_set_parameters_callback(self._on_parameters_set)

    def wrap(
        self, topic: str, callback: Callable[[UInt8MultiArray], None]
    ) -> Callable[[UInt8MultiArray], None]:
        """The subscription callback of incoming link `topic`: faults, then `callback`."""
        injector = self.injectors[topic]

        def on_datagram(msg: UInt8MultiArray) -> None:
            data = datagram_from_msg(msg)
            delivered = injector.apply(data)
            if len(delivered) == 1 and delivered[0] is data:
                callback(msg)
                return
            for datagram in delivered:
                callback(datagram_to_msg(datagram))

        return on_datagram

    def diagnostics(self) -> dict[str, str]:
        """`link_faults <topic>`: 'loss 0.2 ... corrupt 0: dropped 12 ... of 60' per link."""
        return {
            f'link_faults {topic}': f'{injector.config.describe()}: {injector.counts.describe()}'
            for topic, injector in self.injectors.items()
        }

    @property
    def active(self) -> bool:
        """Whether faults are injected on any link now."""
        return any(injector.config.active for injector in self.injectors.values())

    def _values(self) -> dict[str, object]:
        return self.table.check(current_values(self._node, LINK_FAULT_PARAMETERS))

    def _configure(self, values: Mapping[str, object]) -> None:
        for topic, config in link_fault_configs(values, self.incoming).items():
            self.injectors[topic].configure(config)

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Refuse a change that would give a bad configuration (the old one stays)."""
        try:
            values = check_changes(self.table, self._values(), parameters)
            if values is not None:
                link_fault_configs(values, self.incoming)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, parameters: list[Parameter]) -> None:
        if any(p.name in LINK_FAULT_PARAMETERS for p in parameters):
            self._configure(self._values())
            self._node.get_logger().warning(
                'link fault injection now: '
                + '; '.join(
                    f'{topic} {injector.config.describe()}'
                    for topic, injector in self.injectors.items()
                )
            )
