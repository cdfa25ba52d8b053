"""The demo's read-back: the recorded bag -> the executed motion, checked independently.

The executed trajectory is checked with the independent checker (trajectory_check) after two
documented adjustments for measured data: the checker wants q_rad[0] == q_initial exactly and
locked joints exactly at their locked angle (1e-9 rad), while the encoders quantize (2**-20 rad);
so the checked trajectory starts with q_initial at t = 0 (the START instant) followed by the
measured samples, and locked joints are set to their locked angle. The measured deviation of the
locked joints and of the start are reported beside the check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_msgs_py.conversions import header_stamp_s, segments_from_msg
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.joint_bus_watch import track_commands
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.protocol.states import FINAL_STATES
from hrm_msgs_py.protocol.udp import JointCommandSet, MessageType, Status
from hrm_msgs_py.topics import (
    JOINT_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import decode_datagram
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import Scenario, resolve_scenario
from hrm_planner.trajectory_check import CheckReport, check_trajectory

JOINT_BUS_TOPIC_A = JOINT_BUS_TOPIC[Bus.A]
JOINT_BUS_TOPICS = frozenset(JOINT_BUS_TOPIC.values())

# Measured joint states are stamped with the joints' own sample times and each position is
# interpolated between that joint's own samples to the frame's stamp, so finite differences
# stay within the joints' speed limit (the paper run: at most 2.000 deg/s). The speed check of
# measured data keeps a 5 % allowance for a joint that had no earlier sample to interpolate
# from; the summary shows the measured and the joint-reported maxima.
MEASURED_SPEED_TOLERANCE_REL = 0.05


class ReadbackError(Exception):
    """The bag lacks what the read-back needs; the message says what."""


@dataclass(frozen=True)
class BagContents:
    """What the demo reads back from the bag (times are bag timestamps: sim time of receipt)."""

    topics: dict[str, int]  # topic -> message count
    joint_t_s: np.ndarray  # (n,) /joint_states header stamps [s, sim]
    joint_q_rad: np.ndarray  # (n, 7)
    joint_v_rad_s: np.ndarray  # (n, 7)
    start_s: float | None  # receipt of the console's START
    first_track_s: float | None  # the first TRACK joint command on the joint bus after it
    end_s: float | None  # first final STATUS of the task
    notebook_commands: int  # JointCommandSet datagrams the notebook sent
    joint_bus_a_segments: int


@dataclass(frozen=True)
class ExecutedRun:
    """The executed motion from the bag, as the checker and the plot take it."""

    bag_path: Path
    bag: BagContents
    t_s: np.ndarray  # (m,) from START [s, sim]
    q_rad: np.ndarray  # (m, 7)
    deviations: dict[str, float]  # start_deviation_rad, locked_joint_max_deviation_rad
    check: CheckReport  # the independent checker's verdict on (t_s, q_rad)
    clearance_m: list[float]  # (m,) runner.PlanningChecker's minimum distance per sample


def read_bag(bag_dir: Path) -> BagContents:
    """Read the recorded links back: rosbags reads the bag; the CDR is decoded with rclpy, because
    rosbags 0.11 rejects Fast DDS's CDR of a message that ends in an empty float64 sequence (the
    trailing alignment padding fails its size check), e.g. a JointState without efforts."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    t, q, v = [], [], []
    start_s = end_s = first_track_s = None
    # The latest TRACK joint-bus stamp before START is read: within an instant the bag's order
    # is not causal, so START's own instant may list its TRACK command first.
    last_track_s: float | None = None
    commands = segments = 0
    with AnyReader([bag_dir], default_typestore=typestore) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        for connection, stamp_ns, raw in reader.messages():
            topic = connection.topic
            if topic == JOINT_STATES_TOPIC:
                msg = deserialize_message(raw, JointState)
                t.append(header_stamp_s(msg))
                q.append(list(msg.position))
                v.append(list(msg.velocity))
            elif topic in JOINT_BUS_TOPICS:
                segments += topic == JOINT_BUS_TOPIC_A
                if first_track_s is None and track_commands(
                    segments_from_msg(deserialize_message(raw, UInt32MultiArray))
                ):
                    if start_s is None:
                        last_track_s = stamp_ns * 1e-9
                    elif stamp_ns * 1e-9 >= start_s:
                        first_track_s = stamp_ns * 1e-9
            elif topic in (
                UDP_CONSOLE_TO_NOTEBOOK,
                UDP_NOTEBOOK_TO_CONSOLE,
                UDP_NOTEBOOK_TO_INSPECTION,
            ):
                data = bytes(deserialize_message(raw, UInt8MultiArray).data)
                try:
                    datagram = decode_datagram(data, verify_tag=False)
                except LinkError:
                    continue
                if topic == UDP_NOTEBOOK_TO_INSPECTION:
                    commands += isinstance(datagram.payload, JointCommandSet)
                elif datagram.message_type is MessageType.START and start_s is None:
                    start_s = stamp_ns * 1e-9
                    if last_track_s is not None and last_track_s >= start_s:
                        first_track_s = last_track_s
                elif (
                    isinstance(datagram.payload, Status)
                    and start_s is not None
                    and end_s is None
                    and datagram.payload.state in FINAL_STATES
                ):
                    end_s = stamp_ns * 1e-9
    order = np.argsort(t, kind='stable')
    return BagContents(
        topics,
        np.array(t)[order],
        np.array(q).reshape(-1, 7)[order],
        np.array(v).reshape(-1, 7)[order],
        start_s,
        first_track_s,
        end_s,
        commands,
        segments,
    )


def executed_trajectory(
    bag: BagContents, scenario: Scenario, settle_s: float = 1.0
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(t_s from START, q_rad, deviations) of the executed motion, prepared for the checker."""
    if bag.start_s is None:
        raise ReadbackError('the bag holds no START from the console')
    end_s = (bag.end_s if bag.end_s is not None else bag.joint_t_s[-1]) + settle_s
    keep = (bag.joint_t_s > bag.start_s) & (bag.joint_t_s <= end_s)
    t = np.concatenate([[0.0], bag.joint_t_s[keep] - bag.start_s])
    q = np.vstack([scenario.q_initial_rad, bag.joint_q_rad[keep]])
    before = bag.joint_q_rad[bag.joint_t_s <= bag.start_s]
    deviations = {
        'start_deviation_rad': float(np.abs(before[-1] - scenario.q_initial_rad).max())
        if len(before)
        else math.nan
    }
    locked = 0.0
    for joint, angle in scenario.locked_joints_rad.items():
        locked = max(locked, float(np.abs(q[1:, joint - 1] - angle).max(initial=0.0)))
        q[:, joint - 1] = angle
    deviations['locked_joint_max_deviation_rad'] = locked
    unique = np.concatenate([[True], np.diff(t) > 0.0])
    return t[unique], q[unique], deviations


def read_back(bag_dir: Path, scenario: Scenario) -> ExecutedRun:
    """The executed motion of `scenario` recorded in `bag_dir`, checked and with its clearance."""
    bag = read_bag(bag_dir)
    t_s, q_rad, deviations = executed_trajectory(bag, scenario)
    check = check_trajectory(
        resolve_scenario(scenario),
        t_s.tolist(),
        q_rad.tolist(),
        speed_tolerance_rel=MEASURED_SPEED_TOLERANCE_REL,
    )
    checker = PlanningChecker(scenario)
    clearance_m = [checker.min_clearance_m(q, t) for t, q in zip(t_s, q_rad, strict=True)]
    return ExecutedRun(bag_dir, bag, t_s, q_rad, deviations, check, clearance_m)
