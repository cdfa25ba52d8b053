"""Test peer for the `ros2` command: fixed messages on several topics, parameters, a listener.

Run by the ros2cli tests as a separate process (`python talker.py`); prints `ready` once every
publisher exists and `received: <data>` for each std_msgs/String arriving on /cmd.
"""

import sys

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String, UInt8MultiArray

PUBLISH_PERIOD_S = 0.05  # 20 Hz, the rate `ros2 topic hz` must report
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


class Talker(Node):
    """Publishes the messages whose YAML the tests write out by hand."""

    def __init__(self) -> None:
        super().__init__('ros2cli_talker', namespace='/rig')
        self.declare_parameter('gain', 5, ParameterDescriptor(description='an integer'))
        self.declare_parameter('label', 'rig', ParameterDescriptor(description='a string'))
        self.declare_parameter(
            'frozen_s', 1.5, ParameterDescriptor(description='a read-only double', read_only=True)
        )
        self.declare_parameter(
            'weights', [1.0, 2.5], ParameterDescriptor(description='a double array')
        )
        self._chatter = self.create_publisher(String, '/chatter', 10)
        self._joints = self.create_publisher(JointState, '/joint_states', 10)
        self._pose = self.create_publisher(PoseStamped, '/pose', 10)
        self._bytes = self.create_publisher(UInt8MultiArray, '/bytes', 10)
        self._latched = self.create_publisher(String, '/latched', LATCHED_QOS)
        self._latched.publish(String(data='latched once'))
        self.create_subscription(String, '/cmd', self._on_cmd, 10)
        self.create_timer(PUBLISH_PERIOD_S, self._publish)

    def _publish(self) -> None:
        self._chatter.publish(String(data='hello world'))
        joints = JointState(name=['j1', 'j2'], position=[0.5, -1.25])
        joints.header.stamp = Time(sec=7, nanosec=0)
        self._joints.publish(joints)
        pose = PoseStamped()
        pose.header.stamp = Time(sec=12, nanosec=345)
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 1.5, -2.0, 0.25
        pose.pose.orientation.w = 1.0
        self._pose.publish(pose)
        self._bytes.publish(UInt8MultiArray(data=list(range(200))))

    def _on_cmd(self, msg: String) -> None:
        print(f'received: {msg.data}', flush=True)


def main() -> None:
    """Spin the talker and a hidden helper node until SIGINT."""
    rclpy.init()
    talker = Talker()
    hidden = Node('_hidden_helper', namespace='/rig')
    executor = SingleThreadedExecutor()
    executor.add_node(talker)
    executor.add_node(hidden)
    print('ready', flush=True)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        talker.destroy_node()
        hidden.destroy_node()
        rclpy.try_shutdown()
    sys.exit(0)


if __name__ == '__main__':
    main()
