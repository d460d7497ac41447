"""position_controller_node: robust / adaptive computed-torque control of the slider position, or the industrial
cascade beside them (sc_controller.laws.position).

    parameters  mode (robust|adaptive|cascade), lambda_e [1/s], k_gain [A s/rad], eta_beta, eta_gamma,
                cascade_kp [1/s], cascade_kv [A s/rad], cascade_ki [A/rad], cascade_feedforward,
                target_position [m], current_limit [A], the link link.* (sc_model.link) (all at run time); its
                nominal model nominal.* (read-only; sc_controller.parameters)
    subscribes  /joint_states (sensor_msgs/JointState: crank_joint, slider_joint)
    publishes   /drive/current_command (sc_interfaces/CurrentCommand), /controller/state
                (sc_interfaces/ControllerState), both stamped with the JointState answered
    actions     ~/move_slider (sc_interfaces/MoveSlider): a point-to-point move or a reciprocation,
                tracked with the law's desired trajectory (sc_controller.goals, .motion); a goal starts at
                the first sample at or after its start_time and preempts the running one; feedback at
                its first sample, every FEEDBACK_EVERY samples and its last; a cancel decelerates and holds
Every sample is answered at once (lock-step and real time alike), unless the controller's link loses it
(sc_model.link: a pure draw of its stamp, which foc_node makes too): a lost sample is counted and moves nothing.
A sample stamped 0 after others is a new run (a restarted plant): the law starts again from its initial state
(beta_hat, gamma_hat, the branch of branch_angle), with the parameters in force.
"""

from __future__ import annotations

import sys
from math import isfinite

import numpy as np
from sc_interfaces.msg import ControllerState, CurrentCommand
from sc_model.kernel import pack
from sc_model.link import (
    compensation_horizon,
    grown,
    link_config,
    link_from_mapping,
    load_blocks,
    outage_table,
    sample_lost,
)
from sc_model.metrics import TrackingErrors, final_error
from sc_model.sensors import NO_SPEED_SAMPLE, crank_speed_estimate
from sc_model.timing import seconds
from sc_runtime.cdr import (
    ControllerStateFields,
    decode_joint_state,
    encode_controller_state,
    encode_current_command,
    joint_state_decoder,
)
from sc_runtime.component import Component
from sc_runtime.joins import drive_faults_for
from sc_runtime.messages import all_finite, to_stamp
from sc_runtime.parameters import RuntimeParameters, declare_all
from sc_runtime.ports import StampedInput
from sc_runtime.process import component_main
from sc_runtime.qos import loop_qos
from sc_runtime.scheduled import ScheduledParameters
from sc_runtime.topics import TOPIC_CONTROLLER_STATE, TOPIC_CURRENT_COMMAND, TOPIC_JOINTS
from sensor_msgs.msg import JointState

from sc_controller.config import nominal_params, position_gains
from sc_controller.goals import GoalSchedule
from sc_controller.laws.gains import MODES, law_gains
from sc_controller.laws.position import NO_MEMORY, ControlOutput, position_law_in_place
from sc_controller.laws.predictor import FULL, STEP_NS, predicted_state, record_sent, sent_history
from sc_controller.move_slider_server import MoveSliderServer
from sc_controller.parameters import CONTROLLER_RUNTIME, LINK_RUNTIME, check_controller, controller_specs

JOINT_NAMES = ["crank_joint", "slider_joint"]


def joints_problem(stamp: int, layout: bool, theta: float, theta_dot: float, slider: float) -> str | None:  # noqa: ARG001
    """Why a JointState is not one to answer (sc_runtime.ports), or None."""
    if not layout:
        return "not the crank_joint/slider_joint layout"
    if isfinite(theta + theta_dot + slider) or all_finite(theta, theta_dot, slider):  # (a sum of huge ones overflows)
        return None
    return "non-finite joint value"


class PositionControllerNode(Component):
    """Answers every /joint_states sample with a current command iq*."""

    NODE_NAME = "position_controller_node"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        specs = controller_specs()
        values = declare_all(self, specs)
        check_controller(values)
        self.nominal = nominal_params(values)
        self.nominal_packed = pack(self.nominal)  # what the compiled nominal model takes
        self.branch_angle = float(values["branch_angle"])  # the measured angle's once a sample has come
        self.values = {name: values[name] for name in ("mode", *CONTROLLER_RUNTIME, *LINK_RUNTIME)}
        self.gains = position_gains(self.values)
        self.law_gains = pack(law_gains(self.gains))  # what the compiled law takes
        self.law_output = np.zeros(len(ControlOutput._fields))  # its answer to the last sample
        self._take_link(self.values)
        load_blocks()  # the link's compiled blocks loaded now, not at a sample, and the latency-aware law's
        history = sent_history(0.002)
        record_sent(history, 0, 1_000_000, 0.0)
        predicted_state(self.branch_angle, 0.0, 0, 2_000_000, history, self.nominal_packed, STEP_NS)
        self.add_on_set_parameters_callback(RuntimeParameters(specs, values, self._apply_parameters,
                                                              self._check_setting))

        self.drive_current_limit = float(values["drive_current_limit"])
        self.speed_filter = float(values["speed_filter_time_constant"])  # [s], 0: the joint's velocity
        lockstep = bool(values["lockstep"])
        qos = loop_qos(lockstep)
        self.command_pub = self.create_hot_publisher(CurrentCommand, TOPIC_CURRENT_COMMAND, qos,
                                                     int(values["expected_command_subscribers"]))
        self.state_pub = self.create_hot_publisher(ControllerState, TOPIC_CONTROLLER_STATE, qos,
                                                   int(values["expected_state_subscribers"]))
        self.joints_in = StampedInput(self.counts, TOPIC_JOINTS, self._decode, joints_problem, self._on_joints,
                                      self._start_run)
        self.create_hot_subscription(JointState, TOPIC_JOINTS, self.joints_in, qos)
        self.drive_faults = drive_faults_for(self, lockstep)  # real time: the drive's latched faults (pacing)
        self._decode_joints = joint_state_decoder(JOINT_NAMES)
        # The compiled kernels loaded now, not at the first sample (a first call loads one from numba's cache: ~4 ms,
        # 20 periods of a real-time drive late): the speed estimate, and every law's branch run once.
        crank_speed_estimate(NO_SPEED_SAMPLE, 0.0, self.branch_angle, 0.0, self.speed_filter)
        for mode in MODES:
            position_law_in_place(self.branch_angle, 0.0, 0.0, self.branch_angle, 0.0, 0.0,
                                  pack(law_gains(self.gains._replace(mode=mode))), self.nominal_packed,
                                  pack(NO_MEMORY), False, True, self.law_output)
        # Where the slider holds, the running motion, the goals waiting for their start time.
        self.goals = GoalSchedule(self.nominal, self.nominal_packed, self.values["target_position"], self.branch_angle)
        self._desired = 0.0  # [m] the desired slider position of a motion's last sample (diagnostics)
        self._last_position: tuple[float, float] | None = None  # (time [s], slider [m]) of the last sample
        self.move_slider = MoveSliderServer(self, self.goals, lambda: self.gains, lambda: self.branch_angle,
                                            lambda: self._last_position)
        self.scheduled = ScheduledParameters(self, str(values["scheduled_parameters"]))  # run_system --events
        self.runs = 0  # runs started (a restarted plant starts another)
        self._start_run()

    def _take_link(self, values: dict) -> None:
        """The link from the ``link.*`` among ``values`` (sc_model.link: which samples it loses) and the latency-aware
        law's horizon [ns] (latency_compensation, sc_controller.laws.predictor)."""
        link = link_from_mapping(values)
        horizon = compensation_horizon(link, bool(values["latency_compensation"]),
                                       float(values["latency_compensation_scale"]))
        self.link_packed = pack(link_config(link, 1.0, 1.0, horizon))
        self.link_ideal = bool(self.link_packed["ideal"][0])
        self.outages = outage_table(link)
        self.horizon_ns = int(self.link_packed["compensation_ns"][0])
        if not hasattr(self, "sent") or self.sent.shape[0] < sent_history(horizon).shape[0]:
            self.sent = sent_history(horizon)  # (grown when a faster position loop fills it)

    def _start_run(self) -> None:
        """The law from its initial state (beta_hat, gamma_hat, the branch), for a run that starts at stamp 0."""
        self.branch_angle = float(self.get_parameter("branch_angle").value)
        slider = self._last_position[1] if self._last_position is not None else None
        self.move_slider.finish(self.goals.clear(self.values["target_position"], slider, self.branch_angle,
                                      "aborted: the run started again"))
        self.memory = pack(NO_MEMORY)  # the law's (sc_controller.laws.position.PositionMemory)
        self.law_started = False  # the law has answered a sample of this run (its memory is one)
        self.speed = NO_SPEED_SAMPLE  # the speed filter's last sample
        self.joints_in.forget()
        self.final: dict[str, float] = {}
        self.tracking = TrackingErrors()  # of the run: X - X_d and iq* at every sample
        self.lost_samples = 0  # lost on the link this run
        self.sent[0] = 0.0  # the latency-aware law's history empty
        self.runs += 1

    def _check_setting(self, setting: dict) -> None:
        """Raise ValueError when the run-time values ``setting`` (mode and CONTROLLER_RUNTIME's, in their units)
        with the nominal model, the branch and the drive's trip are not a usable controller."""
        check_controller({**setting, **{f"nominal.{k}": v for k, v in self.nominal._asdict().items()},
                          "branch_angle": self.branch_angle, "drive_current_limit": self.drive_current_limit})

    def _apply_parameters(self, changes: dict) -> None:
        """Checked run-time changes (sc_runtime.parameters.RuntimeParameters), applied together before the next
        sample: the gains, and a new target_position [m] to hold."""
        values = {**self.values, **changes}
        changed_target = values["target_position"] != self.values["target_position"]
        self.values = values
        self.gains = position_gains(values)
        self.law_gains = pack(law_gains(self.gains))
        if any(name in LINK_RUNTIME or name.startswith("latency_compensation") for name in changes):
            self._take_link(values)
        if changed_target:
            self.goals.hold(values["target_position"], self.branch_angle)  # a step to it (once no motion runs)

    def _decode(self, data: bytes) -> tuple[int, bool, float, float, float]:
        """(stamp [ns], the crank_joint/slider_joint layout, theta [rad], theta_dot [rad/s], X [m]) of a JointState:
        the plant's exact layout read at once, any other by the general decoder."""
        decoded = self._decode_joints(data)
        if decoded is not None:
            stamp, positions, velocities = decoded
            return stamp, True, positions[0], velocities[0], positions[1]
        stamp, names, positions, velocities = decode_joint_state(data)
        if names[:2] != JOINT_NAMES or len(positions) < 2 or len(velocities) < 2:
            return stamp, False, 0.0, 0.0, 0.0
        return stamp, True, positions[0], velocities[0], positions[1]

    def _on_joints(self, stamp: int, layout: bool, theta: float, theta_dot: float, slider: float) -> None:  # noqa: ARG002
        """A checked sample of the joints (sc_runtime.ports): the law's answer, the goals' progress, the state."""
        if self.scheduled.pending:
            self.scheduled.apply_due(stamp)
        if not self.link_ideal and sample_lost(stamp, self.link_packed, self.outages):
            self.lost_samples += 1  # the link lost it: it never came
            return
        self.branch_angle = theta
        time_s = seconds(stamp)
        self.speed = crank_speed_estimate(self.speed, time_s, theta, theta_dot, self.speed_filter)  # the law's speed
        theta_dot = self.speed.speed
        setpoint, ended = self.goals.step(time_s, slider, self.gains, theta)
        if ended:
            self.move_slider.finish(ended)
        target, target_angle = setpoint.position, setpoint.angle
        law_theta, law_theta_dot = theta, theta_dot
        if self.horizon_ns:  # the latency-aware law: the state when this command applies
            law_theta, law_theta_dot = predicted_state(theta, theta_dot, stamp, self.horizon_ns, self.sent,
                                                       self.nominal_packed, STEP_NS)
        position_law_in_place(law_theta, law_theta_dot, time_s, target_angle, setpoint.speed, setpoint.acceleration,
                              self.law_gains, self.nominal_packed, self.memory, self.law_started,
                              not self.drive_faults.faulted, self.law_output)
        self.law_started = True
        out = ControlOutput._make(self.law_output.tolist())
        if self.horizon_ns:
            while record_sent(self.sent, stamp, stamp + self.horizon_ns, out.iq_ref) == FULL:
                self.sent = grown(self.sent)
        self.command_pub.publish(encode_current_command(stamp, out.iq_ref, 0.0))
        self.counts.published[TOPIC_CURRENT_COMMAND] += 1
        self._last_position = (time_s, slider)
        key = self.goals.key
        if key is not None:
            self._desired = target
            ended = self.goals.observe(time_s, slider, out.iq_ref, theta)
            self.move_slider.feedback(key, stamp, time_s, slider, target, out.sliding_surface, bool(ended))
            self.move_slider.finish(ended)
        g = self.gains
        self.state_pub.publish(encode_controller_state(stamp, ControllerStateFields(
            g.mode, target, target_angle, theta, slider, out.error, out.error_rate, out.sliding_surface,
            out.beta_hat, out.gamma_hat, out.iq_ref_unsaturated, out.iq_ref, g.lambda_e, g.k_gain, g.eta_beta,
            g.eta_gamma, g.current_limit)))
        self.counts.published[TOPIC_CONTROLLER_STATE] += 1
        self.tracking.add(slider - target, out.iq_ref)
        self.final = {"final_time": seconds(stamp), "final_slider_position": slider,
                      "final_error": final_error(slider, target),
                      "final_crank_angle": theta, "final_sliding_surface": out.sliding_surface,
                      "final_beta_hat": out.beta_hat, "final_gamma_hat": out.gamma_hat}

    def report_stamp(self):
        """The simulated time of a status or report: the stamp of the last sample taken (None before the first)."""
        return None if self.joints_in.last is None else to_stamp(self.joints_in.last)

    def metrics(self) -> dict[str, float]:
        """The run's final values, and its tracking over every sample (sc_model.metrics: the studies' too)."""
        if not self.final:
            return {}
        t = self.tracking
        return {**self.final, "peak_iq_ref": t.peak_current, "rms_tracking_error": t.rms_tracking_error,
                "max_tracking_error": t.max_tracking_error, "link_lost_samples": float(self.lost_samples)}

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        final = self.final
        return {"mode": self.gains.mode, "runs started": self.runs,
                "adaptation held (drive faults)": ", ".join(sorted(self.drive_faults.faulted)) or "no",
                "target position [m]": self._desired if self.goals.motion is not None else self.goals.hold_position,
                "motion": "none" if self.goals.motion is None else type(self.goals.motion.motion).__name__,
                "goals waiting": len(self.goals.pending),
                "slider error [mm]": final.get("final_error", 0.0) * 1e3,
                "sliding surface S [1/s]": final.get("final_sliding_surface", 0.0),
                "peak iq* [A]": self.tracking.peak_current, "joint samples lost on the link": self.lost_samples,
                "beta_hat": final.get("final_beta_hat", 0.0),
                "gamma_hat [A]": final.get("final_gamma_hat", 0.0)}


main = component_main(PositionControllerNode)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
