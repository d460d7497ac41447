"""plant_node: the drive's power stage, the PM synchronous motor and the slider-crank mechanism.

The time master of the lock-step protocol (``sc_runtime.lockstep``).
    parameters  the physical values of config/plant.yaml (read-only), and at run time
                load_mass [kg], external_force [N], friction_coefficient [-] (sc_plant.parameters)
    subscribes  /drive/pwm_command (sc_interfaces/PwmCommand), from pwm_publisher_node's writer only
    publishes   /drive/state (sc_interfaces/DriveState) every step, /joint_states
                (sensor_msgs/JointState) at position ticks, /clock at clock ticks,
                /diagnostics when the power stage trips or is reset, /run_report at the end
    services    ~/reset_fault (std_srvs/Trigger): clear a trip once its cause is gone; the lifecycle
                services (a managed node, sc_runtime.managed)
When a period is done, and with which command, is the runtime's pacing (sc_runtime.pacing: in lock-step
the command answering the sample waited for, in real time the newest one at every period's wall-clock
deadline); the node implements the period: the drive's blocks of the closed loop (sc_model.drive). The
power stage trips (a latched fault, zero voltage) when a phase current exceeds drive_current_limit, and
in real time when PWM commands stop for longer than pwm_watchdog while the plant runs.
Lifecycle (as a ros2_control hardware component): configure creates the ports from the parameters and
cleanup releases them (unconfigured, the node has none); the run starts at the first activation. Inactive,
the power stage is disabled: in lock-step the simulation holds (no sample is published; an answer
that comes meanwhile is applied at the next activation), in real time it runs on with zero phase
voltage (the mechanism coasts; the PWM watchdog does not count). cleanup forgets the run: the next
activation starts a new one from t = 0 (the FOC and the controller start theirs at its stamp 0).
shutdown ends the run.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from sc_interfaces.msg import PwmCommand
from sc_model.drive import (
    DRIVE_STATE_FIELDS,
    FAULT,
    JOINT_FIELDS,
    PEAK_CURRENT,
    PHASE_VOLTAGES,
    PUBLISHED_SIZE,
    TRUE_CURRENTS,
    drive_config,
    drive_memory,
    drive_period,
    drive_publish,
    drive_remeasure,
    drive_step,
)
from sc_model.kernel import pack
from sc_model.params import check_params, params_from_mapping
from sc_model.plant import JointMeasurement, drive_of, initial_state
from sc_model.protection import FAULT_COMMAND_TIMEOUT, SAFE_DUTIES, overcurrent, peak_phase_current
from sc_model.sensors import initial_noise_state, sensors_from_mapping
from sc_model.timing import StepSchedule, seconds
from sc_runtime.cdr import decode_pwm
from sc_runtime.diagnostics import CASE_KEYS
from sc_runtime.faults import FaultChannel
from sc_runtime.managed import ManagedComponent
from sc_runtime.messages import all_finite, to_stamp
from sc_runtime.pacing import pacing_for
from sc_runtime.parameters import RuntimeParameters, declare_all
from sc_runtime.ports import StampedInput
from sc_runtime.process import component_main
from sc_runtime.qos import loop_qos
from sc_runtime.scheduled import ScheduledParameters
from sc_runtime.topics import TOPIC_CLOCK, TOPIC_DRIVE_STATE, TOPIC_JOINTS, TOPIC_PWM
from sc_runtime.writer_filter import WriterFilter

from sc_plant.outputs import DriveOutputs
from sc_plant.parameters import check_parameters, parameter_specs


def pwm_problem(stamp: int, duties: tuple[float, float, float]) -> str | None:  # noqa: ARG001
    """Why a PWM command is not one to apply (sc_runtime.ports), or None."""
    a, b, c = duties
    if 0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 and 0.0 <= c <= 1.0:  # (NaN is in no range)
        return None
    return "non-finite duty cycle" if not all_finite(a, b, c) else "duty cycle outside [0, 1]"


class PlantNode(ManagedComponent):
    """Integrates the plant over each current-loop period with the duty cycles it was sent."""

    NODE_NAME = "plant_node"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        specs = parameter_specs()
        values = declare_all(self, specs)
        check_parameters(values)
        self.params = params_from_mapping(values)
        self.packed = pack(self.params)  # what the compiled blocks take
        self.schedule = StepSchedule(values["current_loop_rate"], values["position_loop_rate"], values["clock_rate"])
        self.substeps = int(values["rk4_substeps"])
        lockstep = bool(values["lockstep"])
        self.start_timeout = float(values["start_timeout"])
        self.duration = float(values["duration"])
        self.last_step = self.schedule.steps_for(self.duration) if self.duration > 0 else None
        self.drive_current_limit = float(values["drive_current_limit"])
        self.pwm_publisher_node = str(values["pwm_publisher_node"])
        self.initial_crank_angle = float(values["initial_crank_angle"])
        self.sensors = sensors_from_mapping(values)  # ideal by default: the measurements are the state's
        # The drive's blocks (sc_model.drive) take the limit, the sensors and the delay (lock-step's: real time is
        # delayed anyway) packed.
        self.drive_config = pack(drive_config(self.drive_current_limit, self.sensors,
                                              bool(values["actuation_delay"]) and lockstep))
        self.memory = self._initial_memory()  # the drive's memory (sc_model.drive.DriveMemory, packed)
        self.published = np.zeros(PUBLISHED_SIZE)  # what each period writes to publish (sc_model.drive)
        self._pending: dict[str, float] = {}
        self.add_on_set_parameters_callback(RuntimeParameters(specs, values, self._store_pending,
                                                              self._check_setting))

        self.fault = FaultChannel(self, "power stage", self._fault_cause_remaining,
                                  lambda: self.schedule.stamp_ns(self.k))
        self.pacing = pacing_for(self, lockstep, float(values["step_timeout"]), self._awaited,
                                 float(values["pwm_watchdog"]),
                                 lambda reason, stamp: self.fault.trip(FAULT_COMMAND_TIMEOUT, reason, stamp))
        self.qos = loop_qos(lockstep)
        self.expected = {TOPIC_DRIVE_STATE: int(values["expected_state_subscribers"]),
                         TOPIC_JOINTS: int(values["expected_joint_subscribers"]),
                         TOPIC_CLOCK: int(values["expected_clock_subscribers"])}
        self.pwm_in = StampedInput(self.counts, TOPIC_PWM, decode_pwm, pwm_problem, self.pacing.command,
                                   admit=self.pacing.admit)

        # The first call of a compiled kernel loads it from numba's cache (tens of ms): not in the first step.
        warm = self._initial_memory()
        period, substeps, config = self.schedule.period, self.substeps, self.drive_config
        drive_period(warm, SAFE_DUTIES, 0, True, period, substeps, config, self.packed, self.published)
        drive_step(warm, SAFE_DUTIES, 0, period, substeps, config, self.packed, self.published)
        drive_publish(warm, 0, True, config, self.packed, self.published)
        drive_remeasure(warm, self.packed)

        self.k = 0
        self.run_begun = False  # sample 0 of the run published (at the first activation after a configure)
        self._currents = (0.0, 0.0, 0.0)  # (i_a, i_b, i_c) of the last sample [A]
        self.wall_start = self.wall_end = None
        self.peak_current = 0.0  # the largest phase current of the run [A]
        self._diagnosed = 0  # steps at the last /diagnostics
        self.power_enabled = False  # the lifecycle state is active
        self.scheduled = ScheduledParameters(self, str(values["scheduled_parameters"]))  # run_system --events
        if values["autostart"]:
            self.autostart()

    # -- parameters ---------------------------------------------------------------------------
    def _check_setting(self, setting: dict[str, float]) -> None:
        """Raise ValueError when the run-time values ``setting`` (load_mass [kg], external_force [N],
        friction_coefficient [-]) with the plant's others are not a usable plant."""
        check_params(self.params._replace(**setting))

    def _store_pending(self, changes: dict[str, float]) -> None:
        """Checked run-time changes (sc_runtime.parameters.RuntimeParameters): applied together at the next
        step boundary."""
        self._pending.update(changes)

    def _apply_pending(self) -> None:
        if self._pending:
            self.params = self.params._replace(**self._pending)
            self.packed = pack(self.params)
            self.get_logger().info(f"step {self.k}: applied {self._pending}")
            self._pending = {}

    # -- start ----------------------------------------------------------------------------------
    def not_ready(self) -> str | None:
        """Active, every subscriber matched (the recorder's too: nothing of the run is lost) and the FOC's writer
        known. (The run report waits for its own listeners when it is sent.)"""
        if not self.power_enabled:
            return f"activation (lifecycle state {self.lifecycle_state})"
        unmatched = self.unmatched()
        if unmatched:
            return unmatched
        if not self.pwm_writers.known_writer():
            return f"a publisher of {self.resolve_topic_name(TOPIC_PWM)} ({self.pwm_publisher_node})"
        return None

    # -- lifecycle (sc_runtime.managed) ---------------------------------------------------------
    def configure(self) -> str | None:
        """The node's ports, from its parameters: the drive's samples out, the PWM commands (from
        pwm_publisher_node's writer only; one sent before this configuration is an earlier run's) in."""
        self.outputs = DriveOutputs(self, self.qos, self.expected)
        self.pwm_writers = WriterFilter(self, TOPIC_PWM, self.pwm_publisher_node, self.counts,
                                        attribution_timeout=self.pacing.attribution_timeout)
        self.create_hot_subscription(PwmCommand, TOPIC_PWM, self.pwm_in, self.qos, writers=self.pwm_writers)
        return None

    def activate(self) -> str | None:
        """The power stage enabled: the run starts (or, after a cleanup, a new one), or goes on."""
        self.power_enabled = True
        if not self.started:
            return None  # the runtime starts the run once every peer is there (not_ready)
        if not self.run_begun:
            self._begin_run()
        else:
            self.pacing.resume()
        return None

    def deactivate(self) -> None:
        """The power stage disabled: lock-step holds, real time runs on with zero voltage."""
        self.power_enabled = False
        self.pacing.pause()

    def cleanup(self) -> None:
        """Forget the run and release the ports: the mechanism back at rest, t = 0 at the next activation (after a
        configure)."""
        self.pacing.cleanup()
        self.release_ports()
        self.memory = self._initial_memory()
        self.k = 0
        self.run_begun = False

    def on_start(self) -> None:
        self._begin_run()

    def _begin_run(self) -> None:
        """Publish sample 0; the pacing waits for its answer or starts the deadlines."""
        self.run_begun = True
        self.get_logger().info(f"stepping at {self.schedule.current_loop_rate:g} Hz ({self.pacing.mode})"
                               + (f" for {self.duration:g} s" if self.last_step else ""))
        self.wall_start = time.perf_counter()
        self.scheduled.apply_due(0)
        self._apply_pending()
        self.memory = self._initial_memory()  # (every run draws the same noise)
        self.published[PHASE_VOLTAGES] = 0.0  # no voltage before sample 0
        self._publish_sample()
        self.pacing.begin()

    def _awaited(self) -> str:
        stamp = self.schedule.stamp_ns(self.k)
        return (f"{self.resolve_topic_name(TOPIC_PWM)} from {self.pwm_publisher_node} with stamp "
                f"{seconds(stamp):.6f} s (step {self.k})")

    # -- the period -----------------------------------------------------------------------------
    def _initial_memory(self) -> np.ndarray:
        """The drive's memory at the start of a run: at rest at initial_crank_angle, the noise generator seeded."""
        state = initial_state(self.initial_crank_angle)
        return pack(drive_memory(state, drive_of(state, self.packed), initial_noise_state(self.sensors.noise_seed)))

    def _publish_sample(self) -> None:
        """Sample k of the memory's x_k (sc_model.drive.drive_publish: the power stage trips on an over-current, the
        sensors measure), then publish it."""
        drive_publish(self.memory, self.fault.latch.code, self.schedule.is_position_tick(self.k), self.drive_config,
                      self.packed, self.published)
        self._publish()

    def _publish(self) -> None:
        """Publish sample k, as the compiled period wrote it (sc_model.drive's layout): /joint_states and /clock at
        their ticks, /drive/state always."""
        k = self.k
        stamp_ns = self.schedule.stamp_ns(k)
        position_tick = self.schedule.is_position_tick(k)
        latch = self.fault.latch
        values = self.published.tolist()
        if position_tick:  # first: the controller's sample (in another process it waits for it)
            self.outputs.publish_joints(stamp_ns, JointMeasurement(*values[JOINT_FIELDS]))
        if self.schedule.is_clock_tick(k):
            self.outputs.publish_clock(stamp_ns)
        self._currents = tuple(values[TRUE_CURRENTS])
        peak_current, fault = values[PEAK_CURRENT], int(values[FAULT])
        self.peak_current = max(self.peak_current, peak_current)
        if fault != latch.code:
            self.fault.trip(fault, f"phase current {peak_current:.3f} A beyond the drive's limit "
                            f"{self.drive_current_limit:g} A: zero voltage", stamp_ns)
        self.pacing.published(stamp_ns)
        self.outputs.publish_drive_state(stamp_ns, values[DRIVE_STATE_FIELDS], position_tick, latch.code,
                                         latch.reason)

    def advance(self, duties: tuple[float, float, float]) -> None:
        """The period [t_k, t_k+1) with ``duties`` answering sample k (sc_model.drive.drive_step: the actuation
        delay, zero voltage while tripped), then publish sample k+1: one compiled call for both (drive_period),
        unless the plant's parameters change between them (run-time parameters, scheduled ones)."""
        code = self.fault.latch.code
        stamp = self.schedule.stamp_ns(self.k + 1)
        if not self._pending and not self.scheduled.due(stamp):
            drive_period(self.memory, duties, code, self.schedule.is_position_tick(self.k + 1), self.schedule.period,
                         self.substeps, self.drive_config, self.packed, self.published)
            self.k += 1
            self._publish()
            return
        drive_step(self.memory, duties, code, self.schedule.period, self.substeps, self.drive_config, self.packed,
                   self.published)
        self.k += 1
        self.scheduled.apply_due(stamp)
        if self._pending:  # a change of the plant's parameters: the sample of the new ones
            self._apply_pending()
            drive_remeasure(self.memory, self.packed)
        self._publish_sample()

    def end(self) -> None:
        """The run's last step is done."""
        self.wall_end = time.perf_counter()
        self.finish("ok")

    def _fault_cause_remaining(self) -> str | None:
        """Why a reset of the power stage must wait, or None (see FaultChannel)."""
        if overcurrent(self._currents, self.drive_current_limit):
            peak = peak_phase_current(self._currents)
            return f"phase current {peak:.3f} A still beyond {self.drive_current_limit:g} A"
        return self.pacing.fault_cause()

    # -- report ---------------------------------------------------------------------------------
    def on_stop(self) -> None:
        self.end()

    def report_stamp(self):
        return to_stamp(self.schedule.stamp_ns(self.k))

    def fault_lines(self) -> list[str]:
        return self.fault.report_lines()

    def diagnostic_state(self) -> tuple[bytes, str]:
        return self.fault.diagnostic_state() or super().diagnostic_state()

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        steps, self._diagnosed = self.k - self._diagnosed, self.k
        return {**self.fault.diagnostic_values(), "simulated time [s]": seconds(self.schedule.stamp_ns(self.k)),
                "step rate [1/s]": steps / elapsed, "real-time factor": steps * self.schedule.period / elapsed,
                "peak phase current [A]": self.peak_current, "drive current limit [A]": self.drive_current_limit,
                **{key: getattr(self.params, name) for name, key in CASE_KEYS.items()},
                **self.pacing.diagnostic_values()}

    def metrics(self) -> dict[str, float]:
        """End-of-run figures for the report."""
        sim = seconds(self.schedule.stamp_ns(self.k))
        wall_time = (self.wall_end - self.wall_start) if self.wall_start and self.wall_end else 0.0
        return {"simulated_time": sim, "wall_time": wall_time, "steps": float(self.k),
                "real_time_factor": sim / wall_time if wall_time > 0 else 0.0,
                "fault": float(self.fault.latch.code), "faults": float(len(self.fault.history)),
                **self.pacing.metrics(wall_time)}


main = component_main(PlantNode)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
