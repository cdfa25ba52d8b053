"""Pure in-memory rig for the core tests: the central controller core and 7 RT cores on a bus.

Each BC segment is handed to every RT; their answers come back after `latency_s` of simulated
time; the BC's deadline is polled at `poll_step_s`. No ROS involved.
"""

from __future__ import annotations

from hrm_joint_sim.central_controller import CentralConfig, CentralController
from hrm_joint_sim.joint_rt_application import JointRtApplication
from hrm_joint_sim.servo import Servo, ServoConfig
from hrm_msgs_py.mil1553 import Bus, RemoteTerminal, Send, bc_segment
from hrm_msgs_py.protocol.ground_bus import GroundJointCommands, ground_command_word


class Rig:
    """Central controller core + joint RTs, driven frame by frame in simulated time."""

    def __init__(
        self,
        initial_rad: tuple[float, ...] = (0.0,) * 7,
        servo: ServoConfig | None = None,
        latency_s: float = 0.0005,
    ) -> None:
        self.cc = CentralController(CentralConfig(initial_positions_rad=initial_rad))
        self.rts = [
            RemoteTerminal(j, JointRtApplication(Servo(servo or ServoConfig(), q)))
            for j, q in zip(range(1, 8), initial_rad, strict=True)
        ]
        self.latency_s = latency_s
        self.time_s = 0.0
        self.sequence = 0
        self.samples = []
        self.bus_log: list[Send] = []

    def ground_command(self, positions_rad, velocities_rad_s, isolated_mask: int = 0) -> None:
        """Deliver one ground joint command set on ground bus A, as ground inspection would."""
        self.sequence = (self.sequence + 1) & 0xFFFF
        message = GroundJointCommands(
            self.sequence, positions_rad, velocities_rad_s, isolated_mask
        )
        segment = bc_segment(ground_command_word(False, 1), message.to_words())
        assert self.cc.on_ground_segment(Bus.A, segment, self.time_s) is not None

    def run_frame(self) -> None:
        """One minor frame: start it, deliver each command and answer, poll deadlines."""
        frame_s = self.cc.config.schedule.minor_frame_s
        start = self.time_s
        sends = self.cc.start_frame(start)
        while True:
            while sends:
                send = sends.pop(0)
                self.bus_log.append(send)
                answers = [
                    a
                    for rt in self.rts
                    if (a := rt.on_bc_segment(send.bus, send.segment, self.time_s))
                ]
                for answer in answers:
                    self.time_s += self.latency_s
                    sends += self.cc.on_joint_segment(send.bus, answer, self.time_s)
            deadline = self.cc.bc.deadline_s()
            if deadline is None:
                break
            self.time_s = max(self.time_s, deadline)
            sends = self.cc.poll(self.time_s)
        sample = self.cc.take_joint_state()
        if sample is not None:
            self.samples.append(sample)
        self.time_s = start + frame_s
