"""position_controller_node: robust / adaptive computed-torque control of the slider position.

    parameters  mode (robust|adaptive), lambda_e [1/s], k_gain [A s/rad], eta_beta, eta_gamma,
                target_position [m], current_limit [A] (all at run time)
    subscribes  /joint_states (sensor_msgs/JointState: crank_joint, slider_joint)
    publishes   /drive/current_command (sc_interfaces/CurrentCommand), /controller/state
                (sc_interfaces/ControllerState), both stamped with the JointState answered
"""

from __future__ import annotations

import math
import struct
import sys

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sc_interfaces.msg import ControllerState, CurrentCommand
from sc_plant.cdr import CdrError, decode_joint_state, encode_controller_state, encode_current_command
from sc_plant.lockstep import (
    TOPIC_CONTROLLER_STATE,
    TOPIC_CURRENT_COMMAND,
    TOPIC_JOINTS,
    WAIT_SLICE,
    HotCallbackGroup,
    HotLoop,
    all_finite,
    loop_qos,
    wait_for_subscribers,
)
from sc_plant.model.mechanism import crank_angle_for_slider
from sc_plant.model.params import load_node_config, params_from_mapping
from sc_plant.node_runtime import Counts, RunReporter, declare, init_process, run_node
from sc_plant.timing import seconds
from sensor_msgs.msg import JointState

from sc_controller.config import CONTROLLER_KEY, computed_torque_gains, load_config
from sc_controller.laws.computed_torque import MODES, computed_torque_step

RUNTIME = {
    "lambda_e": ("lambda_e of S = de/dt + lambda_e e, eqn 30 [1/s]", 1e-6, 1e4),
    "k_gain": ("K of the -K S term, eqn 38 [A s/rad]", 0.0, 1e3),
    "eta_beta": ("adaptation gain of beta_hat, eqn 48", 0.0, 1e6),
    "eta_gamma": ("adaptation gain of gamma_hat, eqn 49", 0.0, 1e6),
    "target_position": ("slider target X* [m]", -10.0, 10.0),
    "current_limit": ("|iq*| limit of the drive [A]", 1e-3, 100.0),
}
JOINT_NAMES = ["crank_joint", "slider_joint"]


class PositionControllerNode(Node):
    """Answers every /joint_states sample with a current command iq*."""

    def __init__(self) -> None:
        super().__init__("position_controller_node")
        self.hot: HotLoop | None = None  # the hot-topic loop, once the run has started
        self.reporter = RunReporter(self)  # declares its parameter before the set-parameters callback
        defaults = load_config(CONTROLLER_KEY)
        self.values = {"mode": declare(self, "mode", str(defaults["mode"]), "robust (eqn 38) or adaptive (eqn 42)")}
        for name, (text, low, high) in RUNTIME.items():
            self.values[name] = declare(self, name, float(defaults[name]), text, low=low, high=high)
        self.expected_subscribers = (
            declare(self, "expected_command_subscribers", int(defaults["expected_command_subscribers"]),
                    "subscribers of /drive/current_command to wait for", read_only=True),
            declare(self, "expected_state_subscribers", int(defaults["expected_state_subscribers"]),
                    "subscribers of /controller/state to wait for", read_only=True),
        )
        self.lockstep = declare(self, "lockstep", bool(defaults["lockstep"]),
                                "answer every sample (false: real time, newest sample only)", read_only=True)
        plant_cfg = load_node_config()
        self.nominal = params_from_mapping(plant_cfg).nominal()
        self.branch_angle = float(plant_cfg["initial_crank_angle"])  # the half-turn the motion stays in
        self._check(self.values)
        self.gains = computed_torque_gains(self.values)
        self.target_angle = crank_angle_for_slider(self.values["target_position"], self.nominal, self.branch_angle)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos = loop_qos(self.lockstep)
        self.hot_group = HotCallbackGroup()  # taken by the HotLoop, never by the executor
        self.command_pub = self.create_publisher(CurrentCommand, TOPIC_CURRENT_COMMAND, qos)
        self.state_pub = self.create_publisher(ControllerState, TOPIC_CONTROLLER_STATE, qos)
        self.joint_sub = self.create_subscription(JointState, TOPIC_JOINTS, self._on_joints, qos, raw=True,
                                                 callback_group=self.hot_group)
        self.counts = Counts()
        self.memory = None
        self.last_stamp: int | None = None
        self._ready = False
        self.final: dict[str, float] = {}
        self.peak_iq_ref = 0.0

    def _check(self, values: dict) -> None:
        """Raise ValueError with the reason when ``values`` are not a usable controller setting."""
        if values["mode"] not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {values['mode']!r}")
        for name in RUNTIME:
            if not math.isfinite(values[name]):
                raise ValueError(f"{name} must be finite, got {values[name]}")
        if values["lambda_e"] <= 0.0:
            raise ValueError(f"lambda_e must be > 0 (S must be a stable surface), got {values['lambda_e']}")
        if values["current_limit"] <= 0.0:
            raise ValueError(f"current_limit must be > 0, got {values['current_limit']}")
        crank_angle_for_slider(values["target_position"], self.nominal, self.branch_angle)  # reachable?

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        values = dict(self.values)
        for param in parameters:
            if param.name not in values:
                return SetParametersResult(successful=False, reason=f"{param.name} cannot change while running")
            expected = str if param.name == "mode" else float
            if isinstance(param.value, bool) or not isinstance(param.value, expected):
                return SetParametersResult(successful=False, reason=f"{param.name} must be a {expected.__name__}")
            values[param.name] = param.value
        try:
            self._check(values)
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        # Applied together, before the next sample.
        self.values = values
        self.gains = computed_torque_gains(values)
        self.target_angle = crank_angle_for_slider(values["target_position"], self.nominal, self.branch_angle)
        return SetParametersResult(successful=True)

    def _on_joints(self, data: bytes) -> None:
        try:
            stamp, names, positions, velocities = decode_joint_state(data)
        except (CdrError, struct.error):
            self.counts.drop(TOPIC_JOINTS, "malformed message")
            return
        if names[:2] != JOINT_NAMES or len(positions) < 2 or len(velocities) < 2:
            self.counts.drop(TOPIC_JOINTS, "not the crank_joint/slider_joint layout")
            return
        theta, theta_dot, slider = positions[0], velocities[0], positions[1]
        if not all_finite(theta, theta_dot, slider):
            self.counts.drop(TOPIC_JOINTS, "non-finite joint value")
            return
        if self.last_stamp is not None and stamp <= self.last_stamp:
            self.counts.drop(TOPIC_JOINTS, "stamp not newer than the last sample")
            return
        self.counts.received[TOPIC_JOINTS] += 1
        self.last_stamp = stamp
        self.branch_angle = theta
        out, self.memory = computed_torque_step(
            theta, theta_dot, seconds(stamp), self.target_angle, self.gains, self.nominal, self.memory)
        if not self._ready:
            self._ready = (wait_for_subscribers(self.command_pub, self.expected_subscribers[0], 30.0)
                           and wait_for_subscribers(self.state_pub, self.expected_subscribers[1], 30.0))
        self.command_pub.publish(encode_current_command(stamp, out.iq_ref, 0.0))
        self.counts.published[TOPIC_CURRENT_COMMAND] += 1
        g, target = self.gains, self.values["target_position"]
        self.state_pub.publish(encode_controller_state(stamp, g.mode, (
            target, self.target_angle, theta, slider, out.error, out.error_rate, out.sliding_surface, out.beta_hat,
            out.gamma_hat, out.iq_ref_unsaturated, out.iq_ref, g.lambda_e, g.k_gain, g.eta_beta, g.eta_gamma,
            g.current_limit)))
        self.counts.published[TOPIC_CONTROLLER_STATE] += 1
        self.peak_iq_ref = max(self.peak_iq_ref, abs(out.iq_ref))
        self.final = {"final_time": seconds(stamp), "final_slider_position": slider,
                      "final_slider_error": slider - target,
                      "final_crank_angle": theta, "final_sliding_surface": out.sliding_surface,
                      "peak_iq_ref": self.peak_iq_ref, "final_beta_hat": out.beta_hat,
                      "final_gamma_hat": out.gamma_hat}

    def run(self, stop) -> str:
        """Spin until stopped."""
        executor = SingleThreadedExecutor()
        executor.add_node(self)
        hot = self.hot = HotLoop(self, executor, [self.joint_sub])
        while not stop():
            hot.take_all()
            hot.wait(WAIT_SLICE)
        return "ok"


def main(args=None) -> int:
    """Entry point of ``ros2 run sc_controller position_controller_node``."""
    stop = init_process(args)
    node = PositionControllerNode()
    status = run_node(node, stop)
    node.reporter.publish(node.counts, status, node.final, hot=node.hot)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
