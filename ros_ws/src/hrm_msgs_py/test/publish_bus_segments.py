"""Helper process for test_bus_monitor_node: publishes a fixed set of bus segments.

Run: python publish_bus_segments.py  (in an env where hrm_msgs_py and rclpy import). It waits
until a subscriber (the bus monitor) matches on each topic it uses, publishes, lingers briefly so
reliable delivery completes, and exits 0 (1 if no subscriber matched within 20 s).
"""

import sys
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import UInt32MultiArray

from hrm_msgs_py.conversions import segment_to_msg, topic_qos
from hrm_msgs_py.mil1553 import Bus, BusSegment, StatusWord, bc_segment, rt_segment
from hrm_msgs_py.protocol import ground_bus, joint_bus, states
from hrm_msgs_py.topics import GROUND_BUS_TOPIC, JOINT_BUS_TOPIC


def main() -> int:
    """Publish joint-bus and ground-bus traffic, including one corrupted and one silent RT."""
    rclpy.init()
    node = Node('bus_segment_publisher')
    try:
        joint = node.create_publisher(
            UInt32MultiArray, JOINT_BUS_TOPIC[Bus.A], topic_qos(JOINT_BUS_TOPIC[Bus.A])
        )
        ground = node.create_publisher(
            UInt32MultiArray, GROUND_BUS_TOPIC[Bus.B], topic_qos(GROUND_BUS_TOPIC[Bus.B])
        )
        deadline = time.monotonic() + 20.0
        while joint.get_subscription_count() < 1 or ground.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                return 1
            time.sleep(0.05)
        command = joint_bus.JointCommand(states.JointMode.TRACK, 0.5, -0.25)
        joint.publish(
            segment_to_msg(bc_segment(joint_bus.joint_command_word(3), command.to_words()))
        )
        joint.publish(segment_to_msg(rt_segment(StatusWord(3))))
        joint.publish(segment_to_msg(bc_segment(joint_bus.joint_telemetry_word(4))))
        poll = bc_segment(ground_bus.ground_command_word(True, ground_bus.SA_GROUND_JOINT_STATE))
        state = ground_bus.GroundJointState(7, 2, (0.1,) * 7, (0.0,) * 7)
        answer = rt_segment(StatusWord(10), state.to_words())
        ground.publish(segment_to_msg(poll))
        corrupted = BusSegment('rt', (answer.words[0], answer.words[1] ^ 0x8, *answer.words[2:]))
        ground.publish(segment_to_msg(corrupted))
        ground.publish(segment_to_msg(answer))
        time.sleep(1.0)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
