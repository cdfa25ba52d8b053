"""Writer process for the crash test: records N known messages, reports, then waits to be killed.

Run: python write_bag_until_killed.py BAG_DIR N CHUNK_BYTES. Message i on /joint_states is a
JointState with position [i, 2i, ...] stamped i ms; once all are written it prints
'WROTE N OPEN <open chunk bytes> CHUNKS <chunks written>'.
"""

import sys
import time

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from hrm_ground_inspection.conversions import recorded_topic
from hrm_ground_inspection.recorder import BagRecorder
from hrm_msgs_py.topics import JOINT_STATES_TOPIC


def joint_state(i: int) -> JointState:
    """The i-th test message."""
    return JointState(
        name=[f'joint{j}' for j in range(1, 8)], position=[float(i * j) for j in range(1, 8)]
    )


def main() -> None:
    """Write the messages and hang until SIGKILL."""
    bag_dir, count, chunk = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    recorder = BagRecorder(bag_dir, [recorded_topic(JOINT_STATES_TOPIC)], chunk_bytes=chunk)
    for i in range(count):
        recorder.write(JOINT_STATES_TOPIC, serialize_message(joint_state(i)), i * 1_000_000)
    print(
        f'WROTE {count} OPEN {recorder.open_chunk_bytes} CHUNKS {recorder.stats.chunks}',
        flush=True,
    )
    time.sleep(600)


if __name__ == '__main__':
    main()
