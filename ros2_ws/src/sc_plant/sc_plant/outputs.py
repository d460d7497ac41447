"""plant_node's output ports: /drive/state, /joint_states and /clock, each a hot publisher that waits for the
subscribers the run expects, the samples encoded as CDR (sc_runtime.cdr) and counted."""

from __future__ import annotations

from collections.abc import Sequence

from rosgraph_msgs.msg import Clock
from sc_interfaces.msg import DriveState
from sc_model.plant import JointMeasurement
from sc_runtime.cdr import encode_clock, encode_drive_state, joint_state_encoder
from sc_runtime.topics import TOPIC_CLOCK, TOPIC_DRIVE_STATE, TOPIC_JOINTS
from sensor_msgs.msg import JointState

JOINT_NAMES = ["crank_joint", "slider_joint"]


class DriveOutputs:
    """The three output ports of ``node`` (a Component) with the ``qos`` of the run; ``expected``: the subscribers of
    each topic to wait for before the first sample (plant_node's expected_*_subscribers)."""

    def __init__(self, node, qos, expected: dict[str, int]) -> None:
        self.counts = node.counts
        self.state = node.create_hot_publisher(DriveState, TOPIC_DRIVE_STATE, qos, expected[TOPIC_DRIVE_STATE])
        self.joints = node.create_hot_publisher(JointState, TOPIC_JOINTS, qos, expected[TOPIC_JOINTS])
        self.clock = node.create_hot_publisher(Clock, TOPIC_CLOCK, qos, expected[TOPIC_CLOCK])
        self._encode_joints = joint_state_encoder(JOINT_NAMES)

    def publish_clock(self, stamp_ns: int) -> None:
        """/clock at ``stamp_ns`` [ns]."""
        self.clock.publish(encode_clock(stamp_ns))
        self.counts.published[TOPIC_CLOCK] += 1

    def publish_joints(self, stamp_ns: int, j: JointMeasurement) -> None:
        """/joint_states: crank_joint (theta [rad], theta_dot [rad/s], torque [N m]) and slider_joint (X [m],
        dX/dt [m/s], force [N])."""
        self.joints.publish(self._encode_joints(stamp_ns, (j.crank_angle, j.slider_position),
                                                (j.crank_speed, j.slider_velocity), (j.crank_torque, j.slider_force)))
        self.counts.published[TOPIC_JOINTS] += 1

    def publish_drive_state(self, stamp_ns: int, values: Sequence[float], position_tick: bool, fault: int,
                            reason: str) -> None:
        """/drive/state: ``values`` its ten float fields in message order (the drive's measurement, Vdc [V], the phase
        voltages applied [V], the torque [N m]: sc_model.drive.DRIVE_STATE_FIELDS), the tick and the fault."""
        self.state.publish(encode_drive_state(stamp_ns, values, position_tick, fault, reason))
        self.counts.published[TOPIC_DRIVE_STATE] += 1
