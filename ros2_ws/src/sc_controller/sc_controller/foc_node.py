"""foc_node: the field-oriented current loop of the drive.

    parameters  current_bandwidth [Hz] or kp [V/A] / ki [V/(A s)], voltage_limit [V], the controller's link
                link.* (sc_model.link: latency, jitter [s], sample_loss, command_loss, outage_starts,
                outage_ends [s], seed) (run time); lockstep, command_timeout, command_watchdog [s],
                ramp_rate [A/s], its motor model motor.* (read-only; sc_controller.parameters)
    services    ~/reset_fault (std_srvs/Trigger): clear a latched command-timeout fault; the lifecycle
                services (a managed node, sc_runtime.managed)
    subscribes  /drive/state (sc_interfaces/DriveState), /drive/current_command (CurrentCommand) from
                command_publisher_node's writer only
    publishes   /drive/pwm_command (sc_interfaces/PwmCommand) answering every DriveState,
                /diagnostics (diagnostic_msgs/DiagnosticArray) when its fault state changes
The drive's end of the controller's link (sc_model.link): each current command goes into its delay line (unless
the link loses it) and takes force at its due time, t_k + latency + jitter_k; when no command has come due for
longer than command_watchdog, iq* ramps to zero at ramp_rate and stays there (a latched fault) until
~/reset_fault succeeds with commands back; in lock-step and real time alike (the ideal link: every command in
force at its sample's period). In lock-step, a DriveState with position_tick waits for the current command of the
same stamp, unless the link loses that sample (position_controller_node does not answer it).
A sample (or the current command answering it) stamped 0 after others is a new run (a restarted
plant): the loop starts again from rest
(PI memory, command in force, stamps); a latched fault stays latched until reset. A current command
sent before its ports were created is an earlier run's and is dropped (WriterFilter.not_before).
Lifecycle (as ROS defines it): configure creates its ports from its parameters and cleanup releases them, so
unconfigured it has none and takes no sample; inactive it answers every sample at once with zero voltage (all
phases at mid-bus), its PI at rest; active, it runs the current loop. shutdown ends its run.
"""

from __future__ import annotations

import sys
from math import isfinite

import numpy as np
from sc_interfaces.msg import CurrentCommand, DriveState, PwmCommand
from sc_model.kernel import pack
from sc_model.link import (
    FULL,
    LOST,
    NO_STAMP,
    CommandState,
    delay_line,
    drive_command,
    drive_send,
    grown,
    link_config,
    link_from_mapping,
    load_blocks,
    outage_table,
    sample_lost,
)
from sc_model.protection import FAULT_COMMAND_TIMEOUT, SAFE_DUTIES
from sc_model.timing import seconds
from sc_runtime.cdr import DriveSample, decode_current_command, decode_drive_state, encode_pwm
from sc_runtime.faults import FaultChannel
from sc_runtime.joins import join_for
from sc_runtime.managed import ManagedComponent
from sc_runtime.messages import all_finite, to_stamp
from sc_runtime.parameters import RuntimeParameters, declare_all
from sc_runtime.ports import StampedInput
from sc_runtime.process import component_main
from sc_runtime.qos import loop_qos
from sc_runtime.scheduled import ScheduledParameters
from sc_runtime.topics import TOPIC_CURRENT_COMMAND, TOPIC_DRIVE_STATE, TOPIC_PWM
from sc_runtime.writer_filter import WriterFilter

from sc_controller.config import foc_gains, motor_model
from sc_controller.laws.foc import FocMemory, current_loop_in_place
from sc_controller.parameters import FOC_RUNTIME, LINK_RUNTIME, check_foc, check_link_setting, foc_specs

MAX_CURRENT_REFERENCE = 100.0  # |iq*|, |id*| beyond this are not commands but faults [A]


def command_problem(stamp: int, iq_ref: float, id_ref: float) -> str | None:  # noqa: ARG001
    """Why a current command is not one to apply (sc_runtime.ports), or None."""
    if abs(iq_ref) <= MAX_CURRENT_REFERENCE and abs(id_ref) <= MAX_CURRENT_REFERENCE:  # (NaN is in no range)
        return None
    if not all_finite(iq_ref, id_ref):
        return "non-finite current reference"
    return f"current reference beyond {MAX_CURRENT_REFERENCE:g} A"


def state_problem(stamp: int, sample: DriveSample, position_tick: bool, fault: int) -> str | None:  # noqa: ARG001
    """Why a drive sample is not one to answer (sc_runtime.ports), or None."""
    i_a, i_b, i_c, angle, speed, dc_bus = sample[:6]
    if dc_bus > 0.0 and (isfinite(i_a + i_b + i_c + angle + speed + dc_bus)  # the common case: one test
                         or all_finite(i_a, i_b, i_c, angle, speed, dc_bus)):  # (a sum of huge ones overflows)
        return None
    return "non-finite value or no DC bus"


def check_foc_setting(setting: dict) -> None:
    """Raise ValueError when the run-time values ``setting`` are not a usable setting (the link's, checked whole)."""
    check_link_setting(setting)


class FocNode(ManagedComponent):
    """Answers every DriveState sample with PWM duty cycles."""

    NODE_NAME = "foc_node"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        specs = foc_specs()
        values = declare_all(self, specs)
        check_foc(values)
        self.values = {name: values[name] for name in (*FOC_RUNTIME, *LINK_RUNTIME)}
        lockstep = bool(values["lockstep"])
        self.command_watchdog = float(values["command_watchdog"])
        self.command_watchdog_ns = round(self.command_watchdog * 1e9)
        self.ramp_rate = float(values["ramp_rate"])
        self._take_link(self.values)
        self.command_publisher_node = str(values["command_publisher_node"])
        self.motor = motor_model(values)
        self.gains = foc_gains(self.values, self.motor)
        self.gains_packed = pack(self.gains)  # what the compiled law takes
        self.add_on_set_parameters_callback(RuntimeParameters(specs, values, self._apply_parameters, check_foc_setting))

        # How a sample meets its command: the runtime's (sc_runtime.pacing: lock-step waits at position ticks).
        self.join = join_for(self, lockstep, float(values["command_timeout"]), self._awaited)
        self.qos = loop_qos(lockstep)
        self.expected_pwm_subscribers = int(values["expected_pwm_subscribers"])
        self.command_in = StampedInput(self.counts, TOPIC_CURRENT_COMMAND, decode_current_command, command_problem,
                                       self._on_command, self._start_run)
        self.state_in = StampedInput(self.counts, TOPIC_DRIVE_STATE, decode_drive_state, state_problem,
                                     self._on_state, self._start_run)
        self.fault = FaultChannel(self, "current command watchdog", self._fault_cause_remaining,
                                  lambda: self.last_stamp or 0)
        self.duties = np.zeros(3)  # the current loop's answer to the last sample
        current_loop_in_place(0.0, 0.0, 0.0, 0.0, 0.0, 300.0, 0.0, 0.0, 0.0, False, self.gains_packed,
                              pack(FocMemory()), self.duties)  # the compiled law loaded now, not at a sample
        load_blocks()  # the link's compiled blocks loaded now, not at a sample
        self.scheduled = ScheduledParameters(self, str(values["scheduled_parameters"]))  # run_system --events
        self.runs = 0  # runs started (a restarted plant starts another)
        self._start_run()
        self.configured = False  # configured once: samples are taken (and answered)
        self.controlling = False  # active: the current loop runs (else zero voltage)
        if values["autostart"]:
            self.autostart()

    # -- lifecycle (sc_runtime.managed) ---------------------------------------------------------
    def configure(self) -> str | None:
        """The node's ports, from its parameters: the PWM commands out, the drive's samples and the current commands
        (from command_publisher_node's writer only) in."""
        self.pwm_pub = self.create_hot_publisher(PwmCommand, TOPIC_PWM, self.qos, self.expected_pwm_subscribers)
        self.command_writers = WriterFilter(self, TOPIC_CURRENT_COMMAND, self.command_publisher_node, self.counts,
                                            attribution_timeout=self.join.attribution_timeout)
        self.create_hot_subscription(CurrentCommand, TOPIC_CURRENT_COMMAND, self.command_in, self.qos,
                                     writers=self.command_writers)
        self.create_hot_subscription(DriveState, TOPIC_DRIVE_STATE, self.state_in, self.qos, urgent=True)
        self.configured = True
        return None

    def activate(self) -> str | None:
        self.memory = pack(FocMemory())  # the PI from rest
        self.controlling = True
        return None

    def deactivate(self) -> None:
        """Zero voltage from the next sample on (and for the one waiting for its command, now)."""
        self.controlling = False
        held = self.join.release()
        if held is not None:
            self._answer(*held)

    def cleanup(self) -> None:
        """The ports released (unconfigured, the node takes no sample), the loop back at rest."""
        self.release_ports()
        self.configured = False
        self._start_run()

    def _take_link(self, values: dict) -> None:
        """The link from the ``link.*`` among ``values``, with this drive's watchdog (sc_model.link)."""
        self.link = link_from_mapping(values)
        self.link_packed = pack(link_config(self.link, self.command_watchdog, self.ramp_rate))
        self.link_ideal = bool(self.link_packed["ideal"][0])
        self.outages = outage_table(self.link)
        if not hasattr(self, "line") or self.line.shape[0] < delay_line(self.link, 1e-3).shape[0]:
            self.line = delay_line(self.link, 1e-3)  # (grown when a faster position loop fills it)

    def _start_run(self) -> None:
        """The loop from rest, for a run that starts at stamp 0."""
        self.command_state = pack(CommandState())  # the link's drive end: the command in force, the watchdog
        self.line[0] = 0.0  # the delay line empty
        self.lost_commands = 0  # lost on the link this run
        self.link_mismatch = False  # a command came for a sample this end's link loses
        self.memory = pack(FocMemory())
        self.command = (0.0, 0.0)  # (iq*, id*) the newest command received [A]
        self.command_in.forget()
        self.state_in.forget()
        self.join.release()
        self.runs += 1

    @property
    def applied_iq(self) -> float:
        """iq* the current loop applies [A]: the command in force, or its ramp to zero under a fault."""
        return float(self.command_state["applied_iq"][0])

    @property
    def command_stamp(self) -> int | None:
        """The stamp [ns] of the command in force (None before the run's first)."""
        return self.command_in.last

    @property
    def last_stamp(self) -> int | None:
        """The stamp [ns] of the last sample taken (None before the run's first)."""
        return self.state_in.last

    def report_stamp(self):
        """The simulated time of a status or report: the stamp of the last sample taken (None before the first)."""
        return None if self.last_stamp is None else to_stamp(self.last_stamp)

    def not_ready(self) -> str | None:
        """Configured, and its PWM commands are not sent before the plant (and the recorder) are matched."""
        if not self.configured:
            return f"configuration (lifecycle state {self.lifecycle_state})"
        return self.unmatched()

    def _apply_parameters(self, changes: dict[str, float]) -> None:
        """Checked run-time changes (current_bandwidth [Hz], kp [V/A], ki [V/(A s)], voltage_limit [V];
        sc_runtime.parameters.RuntimeParameters), and the link's link.*: in force from the next sample."""
        self.values = {**self.values, **changes}
        self.gains = foc_gains(self.values, self.motor)
        self.gains_packed = pack(self.gains)
        if any(name in LINK_RUNTIME for name in changes):
            self._take_link(self.values)

    def _awaited(self) -> str:
        link = "" if self.link_ideal else " (a sample this node's link keeps: are both ends' link.* the same?)"
        return (f"{self.resolve_topic_name(TOPIC_CURRENT_COMMAND)} from {self.command_publisher_node} with stamp "
                f"{seconds(self.join.awaited_stamp()):.6f} s{link}")

    def _on_command(self, stamp: int, iq_ref: float, id_ref: float) -> None:
        """A checked current command (sc_runtime.ports): into the link's delay line (in force at its due time); it
        answers a sample waiting for it."""
        self.command = (iq_ref, id_ref)
        sent = drive_send(self.command_state, stamp, iq_ref, self.line, self.link_packed, self.outages)
        while sent == FULL:
            self.line = grown(self.line)
            sent = drive_send(self.command_state, stamp, iq_ref, self.line, self.link_packed, self.outages)
        self.lost_commands += sent == LOST
        if not self.link_ideal and not self.link_mismatch and sample_lost(stamp, self.link_packed, self.outages):
            self.link_mismatch = True  # said once: the run is not the link's model
            self.get_logger().error(
                f"a current command answers the sample at {seconds(stamp):.6f} s, which this node's link.* lose: "
                f"position_controller_node's link.* differ from this node's (set both from one file, or run_system "
                f"--param link.NAME=VALUE)")
        held = self.join.command(stamp)
        if held is not None:
            self._answer(*held)

    def _on_state(self, stamp: int, sample: DriveSample, position_tick: bool, power_stage_fault: int) -> None:
        """A checked drive sample (sc_runtime.ports): answered now, or once its command is there (the join)."""
        if self.scheduled.pending:
            self.scheduled.apply_due(stamp)
        fault = bool(power_stage_fault)
        if position_tick and not self.link_ideal and sample_lost(stamp, self.link_packed, self.outages):
            position_tick = False  # the controller never sees this sample: no command answers it
        if not self.controlling or self.join.sample(stamp, position_tick, self.command_stamp, (sample, fault)):
            self._answer(stamp, sample, fault)

    def _answer(self, stamp: int, sample: DriveSample, power_stage_fault: bool) -> None:
        """PWM duties for the drive's ``sample`` taken at ``stamp`` [ns] (sc_controller.laws.foc.current_loop: its
        PI at rest while the sample says the power stage is off)."""
        if not self.controlling:  # not active: zero voltage, the PI at rest
            self.memory = pack(FocMemory())
            self.pwm_pub.publish(encode_pwm(stamp, *SAFE_DUTIES))
            self.counts.published[TOPIC_PWM] += 1
            return
        iq_ref, id_ref = self._command_in_force(stamp), self.command[1]
        if self.fault.latch.active:
            id_ref = 0.0
        duties = self.duties
        current_loop_in_place(sample.i_a, sample.i_b, sample.i_c, sample.electrical_angle, sample.rotor_speed,
                              sample.dc_bus_voltage, iq_ref, id_ref, seconds(stamp), power_stage_fault,
                              self.gains_packed, self.memory, duties)
        self.pwm_pub.publish(encode_pwm(stamp, *duties.tolist()))
        self.counts.published[TOPIC_PWM] += 1

    def _command_in_force(self, stamp: int) -> float:
        """The iq* to apply at ``stamp`` [ns] (sc_model.link.command_in_force: the newest command due, under the
        watchdog); a trip of the watchdog latches the node's fault, and a reset of it clears the watchdog's."""
        state = self.command_state
        latched = state["watchdog_latched"]
        if latched[0] and not self.fault.latch.active:  # ~/reset_fault since the last period
            latched[0] = False
        iq_ref = drive_command(state, stamp, self.line, self.link_packed)
        if latched[0] and not self.fault.latch.active:
            due = int(state["command_due"][0])
            self.fault.trip(FAULT_COMMAND_TIMEOUT,
                            f"no current command for more than {self.command_watchdog * 1e3:g} ms "
                            f"(the last came due at {seconds(due):.4f} s): iq* ramps to zero", stamp)
        return iq_ref

    def _fault_cause_remaining(self) -> str | None:
        """Why a reset must wait (current commands not back), or None (see FaultChannel)."""
        due = int(self.command_state["command_due"][0])
        if due == NO_STAMP or self.last_stamp is None or self.last_stamp - due > self.command_watchdog_ns:
            return "current commands have not returned"
        return None

    def fault_lines(self) -> list[str]:
        return self.fault.report_lines()

    def diagnostic_state(self) -> tuple[bytes, str]:
        return self.fault.diagnostic_state() or super().diagnostic_state()

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        return {**self.fault.diagnostic_values(),
                "iq* applied [A]": self.applied_iq, "current commands lost on the link": self.lost_commands,
                "current bandwidth [Hz]": self.values["current_bandwidth"], "runs started": self.runs,
                **self.join.diagnostic_values()}

    def metrics(self) -> dict[str, float]:
        return {"fault": float(self.fault.latch.code), "faults": float(len(self.fault.history)),
                "link_lost_commands": float(self.lost_commands), **self.join.metrics()}


main = component_main(FocNode)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
