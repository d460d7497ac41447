"""The batch engine: N scenarios of the closed loop advanced together, compiled, over the machine's cores.

Each scenario is the reference loop's (sc_system.reference_loop.run_reference: measure the drive, trip
on an over-current, at a position tick measure the joints and compute iq*, the FOC's duties, integrate
the plant over the period), run by the same functions: the plant's ``advance``, ``measure_drive`` and
``measure_joints``, the FOC's ``foc_step``, the law's ``computed_torque_kernel`` (the source the nodes run
interpreted, compiled), the power stage's ``overcurrent`` and the sensors' ``measured_drive``,
``measured_joints`` and ``speed_from_angle`` (sc_model.sensors). Nothing here restates an equation: it
only loops, numba's ``prange`` spreading the scenarios over threads. A scenario's trace equals its
reference loop's to round-off (a test holds the paper's six cases to <= 1e-9 rad at every sample).

Scenarios of one batch share the step schedule, the RK4 sub-steps and the duration; each has its own
plant, nominal model, FOC and law gains, sensors, start and drive limit, and what the law tracks: the
paper's step, or a MoveSlider motion from the start (:func:`setpoints`: the controller's goal schedule).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numba import njit, prange
from sc_controller.laws.computed_torque import NO_MEMORY, computed_torque_kernel, law_gains
from sc_controller.laws.foc import FocMemory, foc_step
from sc_model.inverse_kinematics import crank_angle_for_slider
from sc_model.kernel import pack
from sc_model.plant import PlantState, advance, initial_state, joints_of, measure_drive, measure_joints
from sc_model.protection import FAULT_NONE, FAULT_OVERCURRENT, SAFE_DUTIES, overcurrent
from sc_model.sensors import MODULUS, SpeedSample, measured_drive, measured_joints, speed_from_angle
from sc_model.timing import StepSchedule, seconds

# The columns of a trace, one row per position-loop sample (sc_system.reference_loop.TRACE_FIELDS but time).
TRACE = ("crank_angle", "crank_speed", "slider_position", "desired_position", "error", "sliding_surface",
         "beta_hat", "gamma_hat", "iq_ref_unsaturated", "iq_ref", "i_q", "fault")


@njit(cache=True)
def _scenario(i, plants, nominals, focs, gains, setpoints, starts, limits, delays, sensors, filters, period_ns, divider,
              substeps, steps, trace) -> None:
    """Scenario ``i`` over ``steps`` current-loop periods; its samples into ``trace[i]``."""
    p, foc, sensor = plants[i], focs[i], sensors[i]
    counts, scale, noise = sensor.encoder_resolution, sensor.linear_scale_resolution, sensor.current_noise
    ideal = counts <= 0 and scale <= 0.0 and noise <= 0.0
    noise_state = sensor.noise_seed % (MODULUS - 1) + 1  # sc_model.sensors.initial_noise_state
    speed = SpeedSample(math.nan, 0.0, 0.0)  # sc_model.sensors.NO_SPEED_SAMPLE
    time_constant = filters[i]
    nominal = nominals[i:i + 1]
    period = period_ns * 1e-9
    state = PlantState(starts[i], 0.0, 0.0, 0.0)
    drive = measure_drive(state, p)
    no_foc = FocMemory(0.0, 0.0, 0.0, 0.0, False, math.nan)
    foc_memory = no_foc
    memory, started = NO_MEMORY, False
    iq_ref = 0.0
    tripped = False
    previous = SAFE_DUTIES
    row = 0
    for k in range(steps + 1):
        t = (k * period_ns) * 1e-9
        if overcurrent((drive.i_a, drive.i_b, drive.i_c), limits[i]):
            tripped = True
        if tripped:
            foc_memory = no_foc
        measured = drive
        if not ideal:
            measured, noise_state = measured_drive(drive, state.crank_angle, counts, noise, noise_state,
                                                   plants[i:i + 1])
        if k % divider == 0:
            joints = measure_joints(state, p)
            if not ideal:
                joints = measured_joints(joints, counts, scale)
            crank_speed = joints.crank_speed
            if time_constant > 0.0:
                speed = speed_from_angle(speed, t, joints.crank_angle, time_constant)
                crank_speed = speed.speed
            desired = setpoints[i, row]  # X_d, theta_d, d theta_d / dt, d2 theta_d / dt2
            out, memory = computed_torque_kernel(joints.crank_angle, crank_speed, t, desired[1], desired[2],
                                                 desired[3], gains[i], nominal, memory, started, True)
            started = True
            iq_ref = out.iq_ref
            values = trace[i, row]
            values[0], values[1], values[2] = joints.crank_angle, joints.crank_speed, joints.slider_position
            values[3], values[4], values[5] = desired[0], out.error, out.sliding_surface
            values[6], values[7], values[8] = out.beta_hat, out.gamma_hat, out.iq_ref_unsaturated
            values[9], values[10] = out.iq_ref, state.i_q
            values[11] = FAULT_OVERCURRENT if tripped else FAULT_NONE
            row += 1
        foc_out, foc_memory = foc_step((measured.i_a, measured.i_b, measured.i_c), measured.electrical_angle,
                                       measured.rotor_speed, p.dc_bus_voltage, iq_ref, 0.0, t, foc, foc_memory)
        commanded = foc_out.duties
        if delays[i]:
            commanded, previous = previous, foc_out.duties
        duties = SAFE_DUTIES if tripped else commanded
        state, _ = advance(state, duties, period, substeps, p)
        drive = measure_drive(state, p)


@njit(parallel=True, cache=True)
def _simulate(plants, nominals, focs, gains, setpoints, starts, limits, delays, sensors, filters, period_ns, divider,
              substeps, steps, trace) -> None:
    for i in prange(plants.shape[0]):
        _scenario(i, plants, nominals, focs, gains, setpoints, starts, limits, delays, sensors, filters, period_ns,
                  divider, substeps, steps, trace)


def _stack(rows: Sequence) -> np.ndarray:
    """NamedTuples of one type as one structured array (the records the compiled loop reads)."""
    return np.concatenate([pack(row) for row in rows])


def setpoints(setup, goals: Sequence, duration: float) -> np.ndarray:
    """What the law tracks at every position-loop sample [X_d, theta_d, d theta_d/dt, d2 theta_d/dt2]: the step to
    ``setup.target_position``, or the goals (sc_controller.goals.Goal, starting at 0) through the controller's own
    schedule, planned from the measured position at the first sample and held at the target once the profile
    has ended (as when the slider arrives: the setpoint then equals the profile's end to the last bit or two)."""
    if not goals:
        angle = crank_angle_for_slider(setup.target_position, setup.nominal, setup.branch_angle)
        return np.tile([setup.target_position, angle, 0.0, 0.0], (sample_count(setup.schedule, duration), 1))
    joints = measured_joints(joints_of(initial_state(setup.initial_crank_angle), pack(setup.plant)),
                             setup.sensors.encoder_resolution, setup.sensors.linear_scale_resolution)
    return _planned(setup.nominal, setup.target_position, setup.branch_angle, setup.gains, setup.schedule, duration,
                    tuple(goals), joints.slider_position, joints.crank_angle)


@functools.lru_cache(maxsize=256)
def _planned(nominal, hold: float, branch_angle: float, gains, schedule: StepSchedule, duration: float, goals: tuple,
             slider: float, angle: float) -> np.ndarray:
    """:func:`setpoints` of goals from what they depend on (read-only): scenarios that differ in what the planner does
    not see (the plant's load and forces, the sensors' noise, the FOC) plan once. ``slider`` [m], ``angle`` [rad]:
    the measured position at the first sample."""
    from sc_controller.goals import GoalSchedule

    schedule_of_goals = GoalSchedule(nominal, pack(nominal), hold, branch_angle)
    for key, goal in enumerate(goals):
        refusal = schedule_of_goals.submit(key, goal, gains, branch_angle, None, None)
        if refusal is not None:
            raise ValueError(f"the goal {goal} is {refusal.message}")
    rows = []
    for time in times(schedule, duration):
        point, _ = schedule_of_goals.step(float(time), slider, gains, angle)
        rows.append(point)
        motion = schedule_of_goals.motion
        if motion is not None and time >= motion.motion.end:
            schedule_of_goals.observe(float(time), motion.target_position, 0.0, angle)  # arrived: hold there
    planned = np.array(rows)
    planned.setflags(write=False)
    return planned


def simulate(setups: Sequence, duration: float, goals: Sequence[Sequence] | None = None) -> np.ndarray:
    """The scenarios (sc_system.reference_loop.Setup each; ``goals``: each one's MoveSlider goals, none: the step)
    over ``duration`` [s]: their traces, an array (scenario, position-loop sample, column of :data:`TRACE`)."""
    first = setups[0]
    for setup in setups:
        if (setup.schedule, setup.substeps) != (first.schedule, first.substeps):
            raise ValueError("the scenarios of a batch share the step schedule and the RK4 sub-steps")
    schedule = first.schedule
    steps = schedule.steps_for(duration)
    trace = np.zeros((len(setups), sample_count(schedule, duration), len(TRACE)))
    goals = goals if goals is not None else [()] * len(setups)
    desired = np.array([setpoints(s, g, duration) for s, g in zip(setups, goals, strict=True)])
    _simulate(_stack([s.plant for s in setups]), _stack([s.nominal for s in setups]),
              _stack([s.foc for s in setups]), _stack([law_gains(s.gains) for s in setups]), desired,
              np.array([s.initial_crank_angle for s in setups]), np.array([s.drive_current_limit for s in setups]),
              np.array([s.actuation_delay for s in setups]), _stack([s.sensors for s in setups]),
              np.array([s.speed_filter for s in setups]), schedule.period_ns, schedule.position_divider,
              first.substeps, steps, trace)
    return trace


def sample_count(schedule: StepSchedule, duration: float) -> int:
    """The position-loop samples of a run of ``duration`` [s], the first at 0 included."""
    return schedule.steps_for(duration) // schedule.position_divider + 1


def times(schedule: StepSchedule, duration: float) -> np.ndarray:
    """The position-loop sample times [s] of a trace (the reference loop's: the stamps in exact integer ns, then
    seconds)."""
    steps = np.arange(sample_count(schedule, duration), dtype=np.int64) * schedule.position_divider
    return seconds(schedule.stamp_ns(steps))


def warm_up() -> None:
    """Compile the batch loop now (numba caches it beside the installed source; make setup calls this)."""
    from sc_system.reference_loop import make_setup

    simulate([make_setup()], 0.002)


if __name__ == "__main__":
    warm_up()
