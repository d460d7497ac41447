"""The closed loop, wired once: the blocks of one current-loop period composed in :func:`loop_period`.

    period k, t_k = k Tc (the lock-step protocol's order: sc_runtime.lockstep, docs/architecture.md)
    1. drive_sample         the drive's sample of x_k: protection (an over-current latches), sensors  (sc_model.drive)
    2. at a position tick, unless the link loses the sample (sample_lost, sc_model.link):
       crank_speed_estimate the law's speed: the joint's, or filtered from the measured angle      (sc_model.sensors)
       position_law         iq* towards the setpoint (the goal schedule's at this sample)          (sc_controller.laws)
       send_command         the command into the link: the drive's delay line, unless lost          (sc_model.link)
    3. command_in_force     the newest command due by t_k, under the communication-loss watchdog    (sc_model.link)
       current_loop         the FOC's duties from the measured drive and that iq*                   (sc_controller.laws)
    4. drive_advance        the actuation delay, the power stage (zero voltage while tripped), RK4 (sc_model.drive)

One source for every caller: plant_node runs 1 and 4, position_controller_node 2 (sample_lost and the law),
foc_node 2's send_command and 3 (each adds only ports, parameters and time); the reference loop
(sc_system.reference_loop) iterates this function, the goal schedule answering at each tick; the batch engine
(sc_study.batch) compiles it into its loop over scenarios, the schedule planned ahead. A new block of the loop is
one change here and in the node that runs it.

The loop's memory is one record (:class:`LoopState`, packed: a compiled call passes it in ~0.3 us, a NamedTuple
of NamedTuples in ~25 us) that :func:`loop_period` advances in place; its parameters are packed records too
(:class:`LoopParameters`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sc_controller.laws.foc import FocMemory, current_loop
from sc_controller.laws.gains import law_gains
from sc_controller.laws.position import PositionMemory, position_kernel
from sc_controller.laws.predictor import STEP_NS, predicted_state, record_sent, sent_history
from sc_model.drive import DRIVE_RECORD, drive_advance, drive_config, drive_sample
from sc_model.kernel import kernel, pack
from sc_model.link import (
    NO_STAMP,
    command_in_force,
    compensation_horizon,
    delay_line,
    link_config,
    outage_table,
    sample_lost,
    send_command,
)
from sc_model.plant import DriveMeasurement, PlantState, initial_state, measure_drive
from sc_model.protection import FAULT_COMMAND_TIMEOUT, FAULT_NONE, SAFE_DUTIES
from sc_model.sensors import SpeedSample, crank_speed_estimate, initial_noise_state

# The columns of a trace, one row per position-loop sample (the reference loop adds the time in front).
TRACE = ("crank_angle", "crank_speed", "slider_position", "desired_position", "error", "sliding_surface",
         "beta_hat", "gamma_hat", "iq_ref_unsaturated", "iq_ref", "i_q", "fault")


LoopState = NamedTuple("LoopState", [
    *DRIVE_RECORD,  # the plant's state x_k and its true drive measurement (sc_model.drive)
    ("fault", int),  # the power stage's latched fault (sc_model.protection)
    ("noise_state", int),  # the current sensors' noise generator
    ("integral_d", float),  # the FOC's memory (sc_controller.laws.foc.FocMemory) [V]
    ("integral_q", float),  # [V]
    ("error_d", float),  # [A]
    ("error_q", float),  # [A]
    ("foc_saturated", bool),
    ("foc_time", float),  # [s], NaN before the first sample
    ("law_started", bool),  # the position law has a memory (a sample has been answered)
    ("law", int),  # its memory (sc_controller.laws.position.PositionMemory): the law of the last sample
    ("beta_hat", float),
    ("gamma_hat", float),  # [A]
    ("sliding_surface", float),  # [rad/s]
    ("f_n", float),  # [rad/s^2]
    ("law_time", float),  # [s]
    ("law_integrate", bool),
    ("switch_offset", float),  # [A]
    ("switch_time", float),  # [s]
    ("law_speed_error", float),  # the cascade's omega* - theta_dot [rad/s]
    ("law_integral", float),  # its integral I [A]
    ("law_period", float),  # the shortest interval between its samples so far [s]
    ("law_hold", int),  # intervals still to hold after a gap in its samples
    ("speed_time", float),  # the law's speed estimate (sc_model.sensors.SpeedSample) [s], NaN before the first sample
    ("speed_angle", float),  # [rad]
    ("speed", float),  # [rad/s]
    ("iq_ref", float),  # the law's latest command [A]
    ("command_iq", float),  # the drive's end of the link (sc_model.link.CommandState): the command in force [A]
    ("command_stamp", int),  # the stamp of the sample it answers [ns]
    ("command_due", int),  # when it came due [ns]
    ("watchdog_latched", bool),  # the communication-loss watchdog tripped
    ("applied_iq", float),  # iq* the current loop applies [A]
    ("applied_time", int),  # the period it did [ns]
    ("delayed_a", float),  # the answer kept under the actuation delay (duty cycles)
    ("delayed_b", float),
    ("delayed_c", float),
])
LoopState.__doc__ = "The closed loop's memory between two periods, flat (a record of :func:`sc_model.kernel.pack`)."


class LoopParameters(NamedTuple):
    """A scenario's parameters as the compiled period takes them: each a packed record (sc_model.kernel.pack)."""

    plant: np.ndarray  # sc_model.params.PlantParams
    nominal: np.ndarray  # the law's nominal model (PlantParams)
    foc: np.ndarray  # sc_controller.laws.gains.FocGains
    law: np.ndarray  # sc_controller.laws.gains.LawGains
    drive: np.ndarray  # sc_model.drive.DriveConfig
    link: np.ndarray  # sc_model.link.LinkConfig
    outages: np.ndarray  # the link's outages (sc_model.link.outage_table)


def loop_parameters(setup) -> LoopParameters:
    """The packed parameters of ``setup`` (sc_system.reference_loop.Setup)."""
    return LoopParameters(pack(setup.plant), pack(setup.nominal), pack(setup.foc), pack(law_gains(setup.gains)),
                          pack(drive_config(setup.drive_current_limit, setup.sensors, setup.actuation_delay)),
                          pack(link_config(setup.link, setup.command_watchdog, setup.ramp_rate,
                                           compensation_horizon(setup.link, setup.latency_compensation,
                                                                setup.latency_compensation_scale))),
                          outage_table(setup.link))


def initial_delay_line(setup) -> np.ndarray:
    """The drive's empty delay line for ``setup``'s link (sc_model.link.delay_line)."""
    return delay_line(setup.link, setup.schedule.position_divider / setup.schedule.current_loop_rate)


def initial_sent_history(setup) -> np.ndarray:
    """The latency-aware law's empty history of sent commands (sc_controller.laws.predictor)."""
    horizon = compensation_horizon(setup.link, setup.latency_compensation, setup.latency_compensation_scale)
    return sent_history(horizon, setup.schedule.position_divider / setup.schedule.current_loop_rate)


def initial_loop_state(setup) -> np.ndarray:
    """The loop at t = 0 (packed): the mechanism at rest at ``setup.initial_crank_angle``, every memory empty,
    the noise generator seeded, no command yet."""
    state = initial_state(setup.initial_crank_angle)
    drive = measure_drive(state, setup.plant)
    return pack(LoopState(*state, *(float(v) for v in drive), FAULT_NONE, initial_noise_state(setup.sensors.noise_seed),
                          0.0, 0.0, 0.0, 0.0, False, math.nan,
                          False, 0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0,
                          math.nan, 0.0, 0.0, 0.0, 0.0, NO_STAMP, NO_STAMP, False, 0.0, NO_STAMP, *SAFE_DUTIES))


@kernel
def loop_joints(x, params_plant, params_drive):
    """What the encoder and the linear scale report of the loop's state ``x`` (packed LoopState) [rad, m]: the
    sample the goal schedule plans from at a tick (the same block as :func:`loop_period`'s)."""
    r = x[0]
    state = PlantState(r.crank_angle, r.crank_speed, r.i_d, r.i_q)
    drive = DriveMeasurement(r.i_a, r.i_b, r.i_c, r.electrical_angle, r.rotor_speed, r.torque)
    return drive_sample(state, drive, r.fault, True, r.noise_state, params_drive, params_plant).joints


@kernel
def loop_period(k: int, x, setpoint: tuple[float, float, float, float], row, plant, nominal, foc, law, drive, link,
                outages, line, sent, speed_filter: float, period_ns: int, divider: int, substeps: int) -> None:
    """Period k of the closed loop: advance ``x`` (packed LoopState) in place from t_k to t_k+1; at a position
    tick (k % ``divider`` == 0) write the sample into ``row`` (the columns of :data:`TRACE`).

    ``setpoint``: what the law tracks at this tick (X_d [m], theta_d [rad], d theta_d/dt [rad/s], d2 theta_d/dt2
    [rad/s^2]; read at ticks only). ``plant`` .. ``outages``: :class:`LoopParameters`; ``line``: the drive's delay
    line (:func:`initial_delay_line`); ``sent``: the latency-aware law's history (:func:`initial_sent_history`);
    ``speed_filter``: the law's speed filter time constant [s] (0: the joint's
    velocity). ``period_ns``: Tc [ns]; ``substeps``: RK4 steps per period."""
    r = x[0]
    stamp = k * period_ns
    t = stamp * 1e-9  # sc_model.timing.seconds of the exact stamp
    state = PlantState(r.crank_angle, r.crank_speed, r.i_d, r.i_q)
    true_drive = DriveMeasurement(r.i_a, r.i_b, r.i_c, r.electrical_angle, r.rotor_speed, r.torque)
    tick = k % divider == 0
    sample = drive_sample(state, true_drive, r.fault, tick, r.noise_state, drive, plant)  # 1
    fault = sample.fault
    if tick:  # 2
        joints = sample.joints
        row[0], row[1], row[2], row[3] = joints.crank_angle, joints.crank_speed, joints.slider_position, setpoint[0]
        if sample_lost(stamp, link, outages):  # no answer, nothing of the law moves: the row holds its signals
            row[4], row[5], row[6] = joints.crank_angle - setpoint[1], r.sliding_surface, r.beta_hat
            row[7], row[8], row[9], row[10] = r.gamma_hat, r.iq_ref, r.iq_ref, state.i_q
        else:
            speed = crank_speed_estimate(SpeedSample(r.speed_time, r.speed_angle, r.speed), t, joints.crank_angle,
                                         joints.crank_speed, speed_filter)
            memory = PositionMemory(r.law, r.beta_hat, r.gamma_hat, r.sliding_surface, r.f_n, r.law_time,
                                    r.law_integrate, r.switch_offset, r.switch_time, r.law_speed_error, r.law_integral,
                                    r.law_period, r.law_hold)
            theta, theta_dot = joints.crank_angle, speed.speed
            horizon = link[0].compensation_ns
            if horizon > 0:  # the latency-aware law: the state when this command applies
                theta, theta_dot = predicted_state(theta, theta_dot, stamp, horizon, sent, nominal, STEP_NS)
            out, memory = position_kernel(theta, theta_dot, t, setpoint[1], setpoint[2], setpoint[3], law[0], nominal,
                                          memory, r.law_started, True)
            if horizon > 0:
                record_sent(sent, stamp, stamp + horizon, out.iq_ref)  # (the history is sized for the horizon)
            r.law_started = True
            r.law, r.beta_hat, r.gamma_hat = memory.law, memory.beta_hat, memory.gamma_hat
            r.sliding_surface, r.f_n, r.law_time = memory.sliding_surface, memory.f_n, memory.time
            r.law_integrate, r.switch_offset, r.switch_time = memory.integrate, memory.switch_offset, memory.switch_time
            r.law_speed_error, r.law_integral = memory.speed_error, memory.integral
            r.law_period, r.law_hold = memory.period, memory.hold
            r.speed_time, r.speed_angle, r.speed = speed.time, speed.angle, speed.speed
            r.iq_ref = out.iq_ref
            send_command(r, stamp, out.iq_ref, line, link, outages)  # (the line is sized for the link: never full)
            row[4], row[5] = out.error, out.sliding_surface
            row[6], row[7], row[8] = out.beta_hat, out.gamma_hat, out.iq_ref_unsaturated
            row[9], row[10] = out.iq_ref, state.i_q
    iq_ref = command_in_force(r, stamp, line, link)  # 3
    if tick:
        row[11] = fault if fault != FAULT_NONE else (FAULT_COMMAND_TIMEOUT if r.watchdog_latched else FAULT_NONE)
    m = sample.drive
    foc_memory = FocMemory(r.integral_d, r.integral_q, r.error_d, r.error_q, r.foc_saturated, r.foc_time)
    foc_out, foc_memory = current_loop((m.i_a, m.i_b, m.i_c), m.electrical_angle, m.rotor_speed,
                                       plant[0].dc_bus_voltage, iq_ref, 0.0, t, fault != FAULT_NONE, foc,
                                       foc_memory)
    r.integral_d, r.integral_q, r.error_d, r.error_q = (foc_memory.integral_d, foc_memory.integral_q,
                                                        foc_memory.error_d, foc_memory.error_q)
    r.foc_saturated, r.foc_time = foc_memory.saturated, foc_memory.time
    state, _, true_drive, delayed = drive_advance(state, foc_out.duties, (r.delayed_a, r.delayed_b, r.delayed_c),  # 4
                                                  fault, period_ns * 1e-9, substeps, drive, plant)
    r.crank_angle, r.crank_speed, r.i_d, r.i_q = state.crank_angle, state.crank_speed, state.i_d, state.i_q
    r.i_a, r.i_b, r.i_c = true_drive.i_a, true_drive.i_b, true_drive.i_c
    r.electrical_angle, r.rotor_speed, r.torque = true_drive.electrical_angle, true_drive.rotor_speed, true_drive.torque
    r.fault, r.noise_state = fault, sample.noise_state
    r.delayed_a, r.delayed_b, r.delayed_c = delayed
