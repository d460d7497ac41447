"""plant_node: the drive's power stage, the PM synchronous motor and the slider-crank mechanism.

The time master of the lock-step protocol (see ``sc_plant.lockstep``).
    parameters  the physical values of config/plant.yaml (read-only), and at run time
                load_mass [kg], external_force [N], friction_coefficient [-]
    subscribes  /drive/pwm_command (sc_interfaces/PwmCommand), from pwm_publisher_node's writer only
    publishes   /drive/state (sc_interfaces/DriveState) every step, /joint_states
                (sensor_msgs/JointState) at position ticks, /clock at clock ticks,
                /diagnostics when the power stage trips or is reset, /run_report at the end
    services    ~/reset_fault (std_srvs/Trigger): clear a trip once its cause is gone
The power stage trips (a latched fault, zero voltage: sc_plant.protection) when a phase current
exceeds drive_current_limit, and in real time when PWM commands stop for longer than pwm_watchdog.
"""

from __future__ import annotations

import dataclasses
import math
import struct
import sys
import time

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sc_interfaces.msg import DriveState, PwmCommand
from sensor_msgs.msg import JointState

from sc_plant.cdr import CdrError, decode_pwm, encode_clock, encode_drive_state, joint_state_encoder
from sc_plant.lockstep import (
    TOPIC_CLOCK,
    TOPIC_DRIVE_STATE,
    TOPIC_JOINTS,
    TOPIC_PWM,
    HotCallbackGroup,
    HotLoop,
    LockstepTimeoutError,
    all_finite,
    loop_qos,
    spin_until,
    to_stamp,
    wait_for_subscribers,
)
from sc_plant.model.params import check_params, load_node_config, params_from_mapping
from sc_plant.model.plant import advance, initial_state, measure_drive, measure_joints
from sc_plant.node_runtime import Counts, FaultChannel, RunReporter, declare, init_process, run_node
from sc_plant.protection import (
    FAULT_COMMAND_TIMEOUT,
    FAULT_OVERCURRENT,
    applied_duties,
    command_overdue,
    overcurrent,
    peak_phase_current,
)
from sc_plant.timing import StepSchedule, seconds
from sc_plant.writer_filter import WriterFilter

RUNTIME_PARAMETERS = ("load_mass", "external_force", "friction_coefficient")
DESCRIPTIONS = {
    "load_mass": ("mass added to the slider [kg]", 0.0, 100.0),
    "external_force": ("external force F_E on the slider along +x [N]", -1000.0, 1000.0),
    "friction_coefficient": ("dry friction coefficient mu slider/foundation [-]", 0.0, 2.0),
}


class PlantNode(Node):
    """Integrates the plant over each current-loop period with the duty cycles it was sent."""

    def __init__(self) -> None:
        super().__init__("plant_node")
        self.hot: HotLoop | None = None  # the hot-topic loop, once the run has started
        defaults = load_node_config()
        values = {}
        for name, default in defaults.items():
            if name in DESCRIPTIONS:
                text, low, high = DESCRIPTIONS[name]
                values[name] = declare(self, name, default, text, low=low, high=high)
            else:
                values[name] = declare(self, name, default, f"see config/plant.yaml ({name})", read_only=True)
        self.params = params_from_mapping(values)
        self.schedule = StepSchedule(values["current_loop_rate"], values["position_loop_rate"], values["clock_rate"])
        self.substeps = int(values["rk4_substeps"])
        self.lockstep = bool(values["lockstep"])
        self.actuation_delay = bool(values["actuation_delay"]) and self.lockstep  # real time is delayed anyway
        self.step_timeout = float(values["step_timeout"])
        self.start_timeout = float(values["start_timeout"])
        self.expected_state_subscribers = int(values["expected_state_subscribers"])
        self.expected_joint_subscribers = int(values["expected_joint_subscribers"])
        self.expected_clock_subscribers = int(values["expected_clock_subscribers"])
        self.expected_report_subscribers = int(values["expected_report_subscribers"])
        self.duration = float(values["duration"])
        self.pwm_watchdog_ns = round(float(values["pwm_watchdog"]) * 1e9)
        self.drive_current_limit = float(values["drive_current_limit"])
        self.pwm_publisher_node = str(values["pwm_publisher_node"])
        self.state = initial_state(values["initial_crank_angle"])
        self._pending: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos = loop_qos(self.lockstep)
        self.hot_group = HotCallbackGroup()  # taken by the HotLoop, never by the executor
        self.state_pub = self.create_publisher(DriveState, TOPIC_DRIVE_STATE, qos)
        self.joint_pub = self.create_publisher(JointState, TOPIC_JOINTS, qos)
        self.clock_pub = self.create_publisher(Clock, TOPIC_CLOCK, qos)
        self.pwm_sub = self.create_subscription(PwmCommand, TOPIC_PWM, self._on_pwm, qos, raw=True,
                                                 callback_group=self.hot_group)
        self._encode_joints = joint_state_encoder(["crank_joint", "slider_joint"])
        self.counts = Counts()
        self.pwm_writers = WriterFilter(self, TOPIC_PWM, self.pwm_publisher_node, self.counts,
                                        attribution_timeout=0.5 if self.lockstep else 0.0)
        self.reporter = RunReporter(self, self.expected_report_subscribers)
        self.fault = FaultChannel(self, "power stage", self._fault_cause_remaining,
                                  lambda: self.schedule.stamp_ns(self.k))
        self.executor_ = SingleThreadedExecutor()
        self.executor_.add_node(self)

        self.k = 0
        self.duties = (0.5, 0.5, 0.5)  # zero voltage until the first command
        self._pwm_for_k: tuple[float, float, float] | None = None
        self._latest_pwm: tuple[int, tuple[float, float, float]] | None = None
        self._currents = (0.0, 0.0, 0.0)  # (i_a, i_b, i_c) of the last sample [A]
        self.command_age_max = 0  # real time: largest age of the PWM command in force at a deadline [ns]
        self.wall_start = self.wall_end = None
        # Real-time statistics.
        self._publish_wall: dict[int, float] = {}
        self.latencies: list[float] = []
        # Lock-step: wall time from publishing /drive/state(t_k) to taking /drive/pwm_command(t_k) [s],
        # at plain steps (plant -> FOC -> plant) and at position ticks (with the controller's round trip).
        self.exchange_latencies: dict[bool, list[float]] = {False: [], True: []}
        self._published_at = 0.0
        self.missed_deadlines = 0

    # -- parameters ---------------------------------------------------------------------------
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate run-time changes; apply them together at the next step boundary."""
        changes = {}
        for param in parameters:
            if param.name not in RUNTIME_PARAMETERS:
                return SetParametersResult(successful=False, reason=f"{param.name} cannot change while running")
            value = param.value
            if isinstance(value, bool) or not isinstance(value, float):
                return SetParametersResult(successful=False, reason=f"{param.name} must be a double")
            if not math.isfinite(value):
                return SetParametersResult(successful=False, reason=f"{param.name} must be finite, got {value}")
            changes[param.name] = value
        try:
            check_params(dataclasses.replace(self.params, **self._pending, **changes))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._pending.update(changes)
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        if self._pending:
            self.params = dataclasses.replace(self.params, **self._pending)
            self.get_logger().info(f"step {self.k}: applied {self._pending}")
            self._pending = {}

    # -- messages -----------------------------------------------------------------------------
    def _on_pwm(self, data: bytes) -> None:
        try:
            stamp, duties = decode_pwm(data)
        except (CdrError, struct.error):
            self.counts.drop(TOPIC_PWM, "malformed message")
            return
        if not all_finite(*duties):
            self.counts.drop(TOPIC_PWM, "non-finite duty cycle")
            return
        if not all(0.0 <= d <= 1.0 for d in duties):
            self.counts.drop(TOPIC_PWM, "duty cycle outside [0, 1]")
            return
        expected = self.schedule.stamp_ns(self.k)
        if self.lockstep:
            if stamp != expected or self._pwm_for_k is not None:
                self.counts.drop(TOPIC_PWM, "stamp is not the step waited for")
                return
            self._pwm_for_k = duties
            self.exchange_latencies[self.schedule.is_position_tick(self.k)].append(
                time.perf_counter() - self._published_at)
        else:
            if stamp > expected or (self._latest_pwm is not None and stamp <= self._latest_pwm[0]):
                self.counts.drop(TOPIC_PWM, "stamp from the future or not newer than the last")
                return
            self._latest_pwm = (stamp, duties)
            sent = self._publish_wall.pop(stamp, None)
            if sent is not None:
                self.latencies.append(time.perf_counter() - sent)
        self.counts.received[TOPIC_PWM] += 1

    def _publish_sample(self, stamp_ns: int, v_abc: tuple[float, float, float]) -> None:
        position_tick = self.schedule.is_position_tick(self.k)
        if self.schedule.is_clock_tick(self.k):
            self.clock_pub.publish(encode_clock(stamp_ns))
            self.counts.published[TOPIC_CLOCK] += 1
        if position_tick:
            j = measure_joints(self.state, self.params)
            self.joint_pub.publish(self._encode_joints(
                stamp_ns, (j.crank_angle, j.slider_position), (j.crank_speed, j.slider_velocity),
                (j.crank_torque, j.slider_force)))
            self.counts.published[TOPIC_JOINTS] += 1
        m = measure_drive(self.state, self.params)
        self._currents = (m.i_a, m.i_b, m.i_c)
        if overcurrent(self._currents, self.drive_current_limit):
            self.fault.trip(FAULT_OVERCURRENT,
                            f"phase current {peak_phase_current(self._currents):.3f} A beyond the drive's limit "
                            f"{self.drive_current_limit:g} A: zero voltage", stamp_ns)
        latch = self.fault.latch
        self.state_pub.publish(encode_drive_state(
            stamp_ns, (m.i_a, m.i_b, m.i_c, m.electrical_angle, m.rotor_speed, self.params.dc_bus_voltage, *v_abc,
                       m.torque), position_tick, latch.code, latch.reason))
        self._published_at = time.perf_counter()
        self.counts.published[TOPIC_DRIVE_STATE] += 1

    # -- the run ------------------------------------------------------------------------------
    def wait_for_peers(self, stop) -> bool:
        """Block until the FOC, the controller (and the recorder, if expected) are matched."""
        ok = wait_for_subscribers(self.state_pub, self.expected_state_subscribers, self.start_timeout, stop)
        ok = ok and wait_for_subscribers(self.joint_pub, self.expected_joint_subscribers, self.start_timeout, stop)
        ok = ok and wait_for_subscribers(self.clock_pub, self.expected_clock_subscribers, self.start_timeout, stop)
        ok = ok and wait_for_subscribers(self.reporter.publisher, self.expected_report_subscribers,
                                         self.start_timeout, stop)
        ok = ok and spin_until(self.executor_, self.pwm_writers.known_writer, self.start_timeout,
                               f"a publisher of {TOPIC_PWM} ({self.pwm_publisher_node})", stop)
        return ok

    def _fault_cause_remaining(self) -> str | None:
        """Why a reset of the power stage must wait, or None (see FaultChannel)."""
        if overcurrent(self._currents, self.drive_current_limit):
            peak = peak_phase_current(self._currents)
            return f"phase current {peak:.3f} A still beyond {self.drive_current_limit:g} A"
        if not self.lockstep and (self._latest_pwm is None or command_overdue(
                self.schedule.stamp_ns(self.k), self._latest_pwm[0], self.pwm_watchdog_ns)):
            return "PWM commands have not returned"
        return None

    def run(self, stop) -> str:
        """Step until ``duration`` (or a stop signal); return "ok" or the error that ended the run."""
        try:
            if not self.wait_for_peers(stop):
                return "ok"
            last_step = self.schedule.steps_for(self.duration) if self.duration > 0 else None
            self.get_logger().info(
                f"stepping at {self.schedule.current_loop_rate:g} Hz ({'lock-step' if self.lockstep else 'real time'})"
                + (f" for {self.duration:g} s" if last_step else ""))
            v_abc = (0.0, 0.0, 0.0)
            hot = self.hot = HotLoop(self, self.executor_, [self.pwm_sub],
                                     writer_filters={self.pwm_sub: self.pwm_writers})
            self.wall_start = time.perf_counter()
            while not stop():
                self._apply_pending()
                stamp_ns = self.schedule.stamp_ns(self.k)
                self._pwm_for_k = None
                if not self.lockstep:
                    self._publish_wall[stamp_ns] = time.perf_counter()
                self._publish_sample(stamp_ns, v_abc)
                if self.actuation_delay and self.k != last_step:  # [t_k, t_k+1) with the answer to t_k-1
                    delayed = advance(self.state, applied_duties(self.duties, self.fault.latch), self.schedule.period,
                                      self.substeps, self.params)
                if self.lockstep:
                    if not hot.run_until(lambda: self._pwm_for_k is not None, self.step_timeout,
                                         f"{TOPIC_PWM} from foc_node with stamp {seconds(stamp_ns):.6f} s "
                                         f"(step {self.k})", stop):
                        break
                    self.duties = self._pwm_for_k
                else:
                    self._wait_real_time(stamp_ns)
                if self.k == last_step:
                    break
                if self.actuation_delay:
                    self.state, v_abc = delayed
                else:
                    duties = applied_duties(self.duties, self.fault.latch)
                    self.state, v_abc = advance(self.state, duties, self.schedule.period, self.substeps, self.params)
                self.k += 1
            self.wall_end = time.perf_counter()
            return "ok"
        except LockstepTimeoutError as error:
            self.wall_end = time.perf_counter()
            self.get_logger().error(f"plant_node: {error}")
            return f"plant_node: {error}"

    def _wait_real_time(self, stamp_ns: int) -> None:
        """Real-time mode: spin until this period's wall-clock deadline; take the latest command."""
        deadline = self.wall_start + seconds(stamp_ns) + self.schedule.period
        self.hot.serve_if_due()  # services and parameters, also when running behind (then it never waits)
        while True:
            self.hot.take_all()
            remaining = deadline - time.perf_counter()
            if remaining <= 0.0:
                break
            self.hot.wait(remaining)
        if self._latest_pwm is None or self._latest_pwm[0] != stamp_ns:
            self.missed_deadlines += 1
        if self._latest_pwm is not None:
            self.duties = self._latest_pwm[1]
            self.command_age_max = max(self.command_age_max, stamp_ns - self._latest_pwm[0])
            if command_overdue(stamp_ns, self._latest_pwm[0], self.pwm_watchdog_ns):
                self.fault.trip(FAULT_COMMAND_TIMEOUT,
                                f"no PWM command for more than {self.pwm_watchdog_ns / 1e6:g} ms (last at "
                                f"{seconds(self._latest_pwm[0]):.4f} s): zero voltage", stamp_ns)
        stale = [s for s in self._publish_wall if s < stamp_ns - 100 * self.schedule.period_ns]
        for s in stale:
            del self._publish_wall[s]

    def metrics(self) -> dict[str, float]:
        """End-of-run figures for the report."""
        sim = seconds(self.schedule.stamp_ns(self.k))
        wall_time = (self.wall_end - self.wall_start) if self.wall_start and self.wall_end else 0.0
        out = {"simulated_time": sim, "wall_time": wall_time, "steps": float(self.k),
               "real_time_factor": sim / wall_time if wall_time > 0 else 0.0,
               "fault": float(self.fault.latch.code)}
        for tick, name in ((False, "exchange"), (True, "exchange_position_tick")):
            lat = sorted(self.exchange_latencies[tick])
            if lat:
                out[f"{name}_p50"] = lat[len(lat) // 2]
                out[f"{name}_p99"] = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
        if not self.lockstep:
            lat = sorted(self.latencies)
            out["missed_deadlines"] = float(self.missed_deadlines)
            out["command_age_max"] = seconds(self.command_age_max)
            out["achieved_rate"] = self.k / wall_time if wall_time > 0 else 0.0
            if lat:
                out["latency_p50"] = lat[len(lat) // 2]
                out["latency_p99"] = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
                out["latency_max"] = lat[-1]
        return out


def main(args=None) -> int:
    """Entry point of ``ros2 run sc_plant plant_node``."""
    stop = init_process(args)
    node = PlantNode()
    status = run_node(node, stop)
    node.reporter.publish(node.counts, status, node.metrics(), to_stamp(node.schedule.stamp_ns(node.k)), hot=node.hot)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
