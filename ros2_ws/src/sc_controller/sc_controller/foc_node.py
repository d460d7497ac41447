"""foc_node: the field-oriented current loop of the drive.

    parameters  current_bandwidth [Hz] or kp [V/A] / ki [V/(A s)], voltage_limit [V] (run time);
                lockstep, command_timeout, command_watchdog [s], ramp_rate [A/s] (read-only)
    services    ~/reset_fault (std_srvs/Trigger): clear a latched command-timeout fault
    subscribes  /drive/state (sc_interfaces/DriveState), /drive/current_command (CurrentCommand) from
                command_publisher_node's writer only
    publishes   /drive/pwm_command (sc_interfaces/PwmCommand) answering every DriveState,
                /diagnostics (diagnostic_msgs/DiagnosticArray) when its fault state changes
In real time, when current commands stop for longer than command_watchdog, iq* ramps to zero
at ramp_rate and stays there (a latched fault) until ~/reset_fault succeeds with commands back.
In lock-step, a DriveState with position_tick waits for the current command of the same stamp.
"""

from __future__ import annotations

import math
import struct
import sys
import time

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sc_interfaces.msg import CurrentCommand, DriveState, PwmCommand
from sc_plant.cdr import CdrError, decode_current_command, decode_drive_state, encode_pwm
from sc_plant.lockstep import (
    TOPIC_CURRENT_COMMAND,
    TOPIC_DRIVE_STATE,
    TOPIC_PWM,
    WAIT_SLICE,
    HotCallbackGroup,
    HotLoop,
    LockstepTimeoutError,
    all_finite,
    loop_qos,
    wait_for_subscribers,
)
from sc_plant.model.params import load_plant_params
from sc_plant.node_runtime import Counts, FaultChannel, RunReporter, declare, init_process, run_node
from sc_plant.protection import FAULT_COMMAND_TIMEOUT, command_overdue, ramp_to_zero
from sc_plant.timing import seconds
from sc_plant.writer_filter import WriterFilter

from sc_controller.config import FOC_KEY, foc_gains, load_config
from sc_controller.laws.foc import FocMemory, foc_step

RUNTIME = {
    "current_bandwidth": ("closed-loop current bandwidth [Hz]; PI gains by pole-zero cancellation", 1.0, 2500.0),
    "kp": ("PI proportional gain [V/A]; 0 = from current_bandwidth", 0.0, 1000.0),
    "ki": ("PI integral gain [V/(A s)]; 0 = from current_bandwidth", 0.0, 1.0e6),
    "voltage_limit": ("|v_dq| limit [V]; the inverter's Vdc/sqrt(3) also applies", 0.1, 1000.0),
}
MAX_CURRENT_REFERENCE = 100.0  # |iq*|, |id*| beyond this are not commands but faults [A]


class FocNode(Node):
    """Answers every DriveState sample with PWM duty cycles."""

    def __init__(self) -> None:
        super().__init__("foc_node")
        self.hot: HotLoop | None = None  # the hot-topic loop, once the run has started
        self.reporter = RunReporter(self)  # declares its parameter before the set-parameters callback
        defaults = load_config(FOC_KEY)
        self.values = {}
        for name, (text, low, high) in RUNTIME.items():
            self.values[name] = declare(self, name, float(defaults[name]), text, low=low, high=high)
        self.lockstep = declare(self, "lockstep", bool(defaults["lockstep"]), "wait for current commands",
                                read_only=True)
        self.command_timeout = declare(self, "command_timeout", float(defaults["command_timeout"]),
                                       "lock-step wait for a current command [s]", read_only=True)
        self.expected_pwm_subscribers = declare(self, "expected_pwm_subscribers",
                                                int(defaults["expected_pwm_subscribers"]),
                                                "subscribers of /drive/pwm_command to wait for", read_only=True)
        self.command_watchdog = declare(self, "command_watchdog", float(defaults["command_watchdog"]),
                                        "real time: current-command timeout [s]", read_only=True, low=1e-6)
        self.ramp_rate = declare(self, "ramp_rate", float(defaults["ramp_rate"]),
                                 "ramp of iq* to zero after a command timeout [A/s]", read_only=True, low=1e-3)
        self.command_publisher_node = declare(self, "command_publisher_node",
                                              str(defaults["command_publisher_node"]),
                                              "the node whose current commands are accepted", read_only=True)
        self.command_watchdog_ns = round(self.command_watchdog * 1e9)
        self.motor = load_plant_params().nominal()
        self.gains = foc_gains(self.values, self.motor)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        qos = loop_qos(self.lockstep)
        self.hot_group = HotCallbackGroup()  # taken by the HotLoop, never by the executor
        self.pwm_pub = self.create_publisher(PwmCommand, TOPIC_PWM, qos)
        self.state_sub = self.create_subscription(DriveState, TOPIC_DRIVE_STATE, self._on_state, qos, raw=True,
                                                 callback_group=self.hot_group)
        self.command_sub = self.create_subscription(CurrentCommand, TOPIC_CURRENT_COMMAND, self._on_command, qos,
                                                    raw=True, callback_group=self.hot_group)
        self.fault = FaultChannel(self, "current command watchdog", self._fault_cause_remaining,
                                  lambda: self.last_stamp or 0)
        self.applied_iq = 0.0  # iq* applied (the command, or its ramp to zero under a fault) [A]
        self.counts = Counts()
        self.command_writers = WriterFilter(self, TOPIC_CURRENT_COMMAND, self.command_publisher_node, self.counts,
                                            attribution_timeout=0.5 if self.lockstep else 0.0)
        self.memory = FocMemory()
        self.command = (0.0, 0.0)  # (iq*, id*) in force [A]
        self.command_stamp: int | None = None
        self.waiting: tuple[int, tuple, float] | None = None  # (stamp, sample, wall time it started waiting)
        self.last_stamp: int | None = None
        self.last_stamp_applied: int | None = None
        self._ready = False

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        values = dict(self.values)
        for param in parameters:
            if param.name not in RUNTIME:
                return SetParametersResult(successful=False, reason=f"{param.name} cannot change while running")
            if isinstance(param.value, bool) or not isinstance(param.value, float):
                return SetParametersResult(successful=False, reason=f"{param.name} must be a double")
            if not math.isfinite(param.value):
                return SetParametersResult(successful=False, reason=f"{param.name} must be finite")
            values[param.name] = param.value
        self.values = values
        self.gains = foc_gains(values, self.motor)  # takes effect at the next sample
        return SetParametersResult(successful=True)

    def _on_command(self, data: bytes) -> None:
        try:
            stamp, iq_ref, id_ref = decode_current_command(data)
        except (CdrError, struct.error):
            self.counts.drop(TOPIC_CURRENT_COMMAND, "malformed message")
            return
        if not all_finite(iq_ref, id_ref):
            self.counts.drop(TOPIC_CURRENT_COMMAND, "non-finite current reference")
            return
        if abs(iq_ref) > MAX_CURRENT_REFERENCE or abs(id_ref) > MAX_CURRENT_REFERENCE:
            self.counts.drop(TOPIC_CURRENT_COMMAND, f"current reference beyond {MAX_CURRENT_REFERENCE} A")
            return
        if self.command_stamp is not None and stamp <= self.command_stamp:
            self.counts.drop(TOPIC_CURRENT_COMMAND, "stamp not newer than the command in force")
            return
        self.counts.received[TOPIC_CURRENT_COMMAND] += 1
        self.command = (iq_ref, id_ref)
        self.command_stamp = stamp
        if self.waiting is not None and self.waiting[0] == stamp:
            sample = self.waiting
            self.waiting = None
            self._answer(sample[0], sample[1])

    def _on_state(self, data: bytes) -> None:
        try:
            stamp, values, position_tick, power_stage_fault = decode_drive_state(data)
        except (CdrError, struct.error):
            self.counts.drop(TOPIC_DRIVE_STATE, "malformed message")
            return
        if not all_finite(*values[:6]) or values[5] <= 0.0:
            self.counts.drop(TOPIC_DRIVE_STATE, "non-finite value or no DC bus")
            return
        if self.last_stamp is not None and stamp <= self.last_stamp:
            self.counts.drop(TOPIC_DRIVE_STATE, "stamp not newer than the last sample")
            return
        self.counts.received[TOPIC_DRIVE_STATE] += 1
        self.last_stamp = stamp
        if power_stage_fault:
            self.memory = FocMemory()  # the power stage is off: hold the PI at zero (no wind-up for the restart)
        if self.lockstep and position_tick and self.command_stamp != stamp:
            self.waiting = (stamp, values, time.monotonic())
            return
        self._answer(stamp, values)

    def _answer(self, stamp: int, values: tuple[float, ...]) -> None:
        """PWM duties for the sample (i_a, i_b, i_c, theta_e, omega_r, Vdc, ...) taken at ``stamp`` [ns]."""
        if not self._ready:
            self._ready = wait_for_subscribers(self.pwm_pub, self.expected_pwm_subscribers, self.command_timeout)
        iq_ref, id_ref = self.command
        if not self.lockstep:
            iq_ref = self._watchdog(stamp)
            id_ref = 0.0 if self.fault.latch.active else id_ref
        out, self.memory = foc_step(
            values[0:3], values[3], values[4], values[5], iq_ref, id_ref, seconds(stamp), self.gains, self.memory,
        )
        self.pwm_pub.publish(encode_pwm(stamp, *out.duties))
        self.counts.published[TOPIC_PWM] += 1

    def _watchdog(self, stamp: int) -> float:
        """Real time: the iq* to apply at ``stamp`` [ns]; latches a fault when commands have stopped."""
        if command_overdue(stamp, self.command_stamp, self.command_watchdog_ns):
            self.fault.trip(FAULT_COMMAND_TIMEOUT,
                            f"no current command for more than {self.command_watchdog * 1e3:g} ms "
                            f"(last at {seconds(self.command_stamp):.4f} s): iq* ramps to zero", stamp)
        if not self.fault.latch.active:
            self.applied_iq = self.command[0]
        else:
            dt = seconds(stamp - self.last_stamp_applied) if self.last_stamp_applied is not None else 0.0
            self.applied_iq = ramp_to_zero(self.applied_iq, self.ramp_rate, dt)
        self.last_stamp_applied = stamp
        return self.applied_iq

    def _fault_cause_remaining(self) -> str | None:
        """Why a reset must wait (current commands not back), or None (see FaultChannel)."""
        if self.command_stamp is None or self.last_stamp is None or \
                command_overdue(self.last_stamp, self.command_stamp, self.command_watchdog_ns):
            return "current commands have not returned"
        return None

    def run(self, stop) -> str:
        """Spin until stopped; in lock-step fail when a current command is overdue."""
        executor = SingleThreadedExecutor()
        executor.add_node(self)
        hot = self.hot = HotLoop(self, executor, [self.state_sub, self.command_sub],
                                 writer_filters={self.command_sub: self.command_writers})
        try:
            while not stop():
                hot.take_all()
                hot.wait(WAIT_SLICE)
                if self.waiting is not None and time.monotonic() - self.waiting[2] > self.command_timeout:
                    stamp = seconds(self.waiting[0])
                    raise LockstepTimeoutError(
                        f"timed out after {self.command_timeout:g} s waiting for {TOPIC_CURRENT_COMMAND} from "
                        f"position_controller_node with stamp {stamp:.6f} s")
            return "ok"
        except LockstepTimeoutError as error:
            self.get_logger().error(f"foc_node: {error}")
            return f"foc_node: {error}"


def main(args=None) -> int:
    """Entry point of ``ros2 run sc_controller foc_node``."""
    stop = init_process(args)
    node = FocNode()
    status = run_node(node, stop)
    node.reporter.publish(node.counts, status, {"fault": float(node.fault.latch.code)}, hot=node.hot)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
