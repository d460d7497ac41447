"""foc_node: the field-oriented current loop of the drive.

    parameters  current_bandwidth [Hz] or kp [V/A] / ki [V/(A s)], voltage_limit [V] (run time);
                lockstep, command_timeout, command_watchdog [s], ramp_rate [A/s], its motor model
                motor.* (read-only; sc_controller.parameters)
    services    ~/reset_fault (std_srvs/Trigger): clear a latched command-timeout fault; the lifecycle
                services (a managed node, sc_runtime.managed)
    subscribes  /drive/state (sc_interfaces/DriveState), /drive/current_command (CurrentCommand) from
                command_publisher_node's writer only
    publishes   /drive/pwm_command (sc_interfaces/PwmCommand) answering every DriveState,
                /diagnostics (diagnostic_msgs/DiagnosticArray) when its fault state changes
In real time, when current commands stop for longer than command_watchdog, iq* ramps to zero
at ramp_rate and stays there (a latched fault) until ~/reset_fault succeeds with commands back.
In lock-step, a DriveState with position_tick waits for the current command of the same stamp.
A sample (or the current command answering it) stamped 0 after others is a new run (a restarted
plant): the loop starts again from rest
(PI memory, command in force, stamps); a latched fault stays latched until reset. A current command
sent before this node started is an earlier run's and is dropped (WriterFilter.not_before).
Lifecycle: unconfigured, it takes no sample; configured but not active (inactive, or unconfigured again
after a cleanup), it answers every sample at once with zero voltage (all phases at mid-bus), its PI at
rest; active, it runs the current loop. shutdown ends its run.
"""

from __future__ import annotations

import struct
import sys
import time

from sc_interfaces.msg import CurrentCommand, DriveState, PwmCommand
from sc_model.kernel import pack
from sc_model.protection import FAULT_COMMAND_TIMEOUT, SAFE_DUTIES, command_overdue, ramp_to_zero
from sc_model.timing import seconds
from sc_runtime.cdr import CdrError, DriveSample, decode_current_command, decode_drive_state, encode_pwm
from sc_runtime.faults import FaultChannel
from sc_runtime.managed import ManagedComponent
from sc_runtime.messages import all_finite
from sc_runtime.parameters import RuntimeParameters, declare_all
from sc_runtime.process import component_main
from sc_runtime.qos import loop_qos
from sc_runtime.topics import TOPIC_CURRENT_COMMAND, TOPIC_DRIVE_STATE, TOPIC_PWM
from sc_runtime.writer_filter import WriterFilter

from sc_controller.config import foc_gains, motor_model
from sc_controller.laws.foc import FocMemory, current_loop
from sc_controller.parameters import FOC_RUNTIME, check_foc, foc_specs

MAX_CURRENT_REFERENCE = 100.0  # |iq*|, |id*| beyond this are not commands but faults [A]


class FocNode(ManagedComponent):
    """Answers every DriveState sample with PWM duty cycles."""

    NODE_NAME = "foc_node"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        values = declare_all(self, foc_specs())
        check_foc(values)
        self.values = {name: values[name] for name in FOC_RUNTIME}
        self.lockstep = bool(values["lockstep"])
        self.expected_pwm_subscribers = int(values["expected_pwm_subscribers"])
        self.command_watchdog = float(values["command_watchdog"])
        self.command_watchdog_ns = round(self.command_watchdog * 1e9)
        self.ramp_rate = float(values["ramp_rate"])
        self.command_publisher_node = str(values["command_publisher_node"])
        self.motor = motor_model(values)
        self.gains = foc_gains(self.values, self.motor)
        self.gains_packed = pack(self.gains)  # what the compiled law takes
        self.add_on_set_parameters_callback(RuntimeParameters(foc_specs(), values, self._apply_parameters))

        qos = loop_qos(self.lockstep)
        self.pwm_pub = self.create_hot_publisher(PwmCommand, TOPIC_PWM, qos)
        self.command_writers = WriterFilter(self, TOPIC_CURRENT_COMMAND, self.command_publisher_node, self.counts,
                                            attribution_timeout=0.5 if self.lockstep else 0.0)
        self.create_hot_subscription(CurrentCommand, TOPIC_CURRENT_COMMAND, self._on_command, qos,
                                     writers=self.command_writers)
        self.create_hot_subscription(DriveState, TOPIC_DRIVE_STATE, self._on_state, qos)
        self.command_wait = self.create_wait(float(values["command_timeout"]), self._awaited)
        self.fault = FaultChannel(self, "current command watchdog", self._fault_cause_remaining,
                                  lambda: self.last_stamp or 0)
        for memory in (FocMemory(), FocMemory()._replace(time=0.0)):  # load the compiled law (both versions) now
            current_loop((0.0, 0.0, 0.0), 0.0, 0.0, 300.0, 0.0, 0.0, 0.0, False, self.gains_packed, memory)
        self.runs = 0  # runs started (a restarted plant starts another)
        self._start_run()
        self.command_waits, self.longest_wait = 0, 0.0  # lock-step waits for a current command, the longest [s]
        self.configured = False  # configured once: samples are taken (and answered)
        self.controlling = False  # active: the current loop runs (else zero voltage)
        if values["autostart"]:
            self.autostart()

    # -- lifecycle (sc_runtime.managed) ---------------------------------------------------------
    def configure(self) -> str | None:
        self.configured = True
        return None

    def activate(self) -> str | None:
        self.memory = FocMemory()  # the PI from rest
        self.controlling = True
        return None

    def deactivate(self) -> None:
        """Zero voltage from the next sample on (and for the one waiting for its command, now)."""
        self.controlling = False
        if self.waiting is not None:
            waiting, self.waiting = self.waiting, None
            self.command_wait.disarm()
            self._answer(*waiting)

    def cleanup(self) -> None:
        self.configured = False  # (the runtime has started it: it answers with zero voltage until configured)
        self._start_run()

    def _start_run(self) -> None:
        """The loop from rest, for a run that starts at stamp 0."""
        self.applied_iq = 0.0  # iq* applied (the command, or its ramp to zero under a fault) [A]
        self.memory = FocMemory()
        self.command = (0.0, 0.0)  # (iq*, id*) in force [A]
        self.command_stamp: int | None = None
        self.waiting: tuple[int, DriveSample, bool] | None = None  # lock-step: the sample waiting for its command
        self.last_stamp: int | None = None
        self.last_stamp_applied: int | None = None
        self.command_wait.disarm()
        self.runs += 1

    def not_ready(self) -> str | None:
        """Configured, and its PWM commands are not sent before the plant (and the recorder) are matched."""
        if not self.configured:
            return f"configuration (lifecycle state {self.lifecycle_state})"
        if self.pwm_pub.get_subscription_count() < self.expected_pwm_subscribers:
            return (f"{self.expected_pwm_subscribers} subscriber(s) of {self.pwm_pub.topic_name} "
                    f"(have {self.pwm_pub.get_subscription_count()})")
        return None

    def _apply_parameters(self, changes: dict[str, float]) -> None:
        """Checked run-time changes (current_bandwidth [Hz], kp [V/A], ki [V/(A s)], voltage_limit [V];
        sc_runtime.parameters.RuntimeParameters): the gains from them, in force from the next sample."""
        self.values = {**self.values, **changes}
        self.gains = foc_gains(self.values, self.motor)
        self.gains_packed = pack(self.gains)

    def _awaited(self) -> str:
        return (f"{self.resolve_topic_name(TOPIC_CURRENT_COMMAND)} from {self.command_publisher_node} with stamp "
                f"{seconds(self.waiting[0]) if self.waiting else 0.0:.6f} s")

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
            if stamp != 0:
                self.counts.drop(TOPIC_CURRENT_COMMAND, "stamp not newer than the command in force")
                return
            self._start_run()  # the answer to a new run's first sample, here before that sample

        self.counts.received[TOPIC_CURRENT_COMMAND] += 1
        self.command = (iq_ref, id_ref)
        self.command_stamp = stamp
        if self.waiting is not None and self.waiting[0] == stamp:
            waiting, self.waiting = self.waiting, None
            self.longest_wait = max(self.longest_wait, time.monotonic() - self.command_wait.since)
            self.command_wait.disarm()
            self._answer(*waiting)

    def _on_state(self, data: bytes) -> None:
        try:
            stamp, sample, position_tick, power_stage_fault = decode_drive_state(data)
        except (CdrError, struct.error):
            self.counts.drop(TOPIC_DRIVE_STATE, "malformed message")
            return
        if not all_finite(*sample[:6]) or sample.dc_bus_voltage <= 0.0:
            self.counts.drop(TOPIC_DRIVE_STATE, "non-finite value or no DC bus")
            return
        if self.last_stamp is not None and stamp <= self.last_stamp:
            if stamp != 0:
                self.counts.drop(TOPIC_DRIVE_STATE, "stamp not newer than the last sample")
                return
            self._start_run()  # the first sample of a new run (a restarted plant)
        self.counts.received[TOPIC_DRIVE_STATE] += 1
        self.last_stamp = stamp
        if self.lockstep and position_tick and self.command_stamp != stamp and self.controlling:
            self.waiting = (stamp, sample, bool(power_stage_fault))
            self.command_wait.arm()
            self.command_waits += 1
            return
        self._answer(stamp, sample, bool(power_stage_fault))

    def _answer(self, stamp: int, sample: DriveSample, power_stage_fault: bool) -> None:
        """PWM duties for the drive's ``sample`` taken at ``stamp`` [ns] (sc_controller.laws.foc.current_loop: its
        PI at rest while the sample says the power stage is off)."""
        if not self.controlling:  # not active: zero voltage, the PI at rest
            self.memory = FocMemory()
            self.pwm_pub.publish(encode_pwm(stamp, *SAFE_DUTIES))
            self.counts.published[TOPIC_PWM] += 1
            return
        iq_ref, id_ref = self.command
        if not self.lockstep:
            iq_ref = self._watchdog(stamp)
            id_ref = 0.0 if self.fault.latch.active else id_ref
        out, self.memory = current_loop(
            (sample.i_a, sample.i_b, sample.i_c), sample.electrical_angle, sample.rotor_speed, sample.dc_bus_voltage,
            iq_ref, id_ref, seconds(stamp), power_stage_fault, self.gains_packed, self.memory,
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

    def fault_lines(self) -> list[str]:
        return self.fault.report_lines()

    def diagnostic_state(self) -> tuple[bytes, str]:
        return self.fault.diagnostic_state() or super().diagnostic_state()

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        values = {**self.fault.diagnostic_values(), "iq* applied [A]": self.applied_iq if not self.lockstep
                  else self.command[0], "current bandwidth [Hz]": self.values["current_bandwidth"],
                  "runs started": self.runs}
        if self.lockstep:
            values["lock-step: waits for a current command"] = self.command_waits
            values["lock-step: longest wait [ms]"] = self.longest_wait * 1e3
        return values

    def metrics(self) -> dict[str, float]:
        return {"fault": float(self.fault.latch.code), "faults": float(len(self.fault.history))}


main = component_main(FocNode)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
