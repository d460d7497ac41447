"""The batch engine: N scenarios of the closed loop advanced together, compiled, over the machine's cores.

Each scenario iterates the closed loop's one period (sc_system.loop.loop_period: the blocks the nodes run,
wired once), as the reference loop does (sc_system.reference_loop.run_reference); here it is compiled into a
loop over the scenarios that numba's ``prange`` spreads over threads. Nothing here restates a block: it only
loops. A scenario's trace equals its reference loop's to round-off (a test holds the paper's six cases to
<= 1e-9 rad at every sample).

Scenarios of one batch share the step schedule, the RK4 sub-steps and the duration; each has its own
parameters (sc_system.loop.LoopParameters: plant, nominal model, FOC and law gains, sensors, drive limit and
actuation delay), start and speed filter, and what the law tracks: the paper's step, or a MoveSlider motion
from the start, planned ahead by the controller's own goal schedule (:func:`setpoints`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
from numba import njit, prange
from sc_model.inverse_kinematics import crank_angle_for_slider
from sc_model.kernel import pack
from sc_model.link import sample_lost
from sc_model.timing import StepSchedule, seconds
from sc_system.loop import (
    TRACE,
    initial_delay_line,
    initial_loop_state,
    initial_sent_history,
    loop_joints,
    loop_parameters,
    loop_period,
)


@njit(parallel=True, cache=True)
def _simulate(states, plants, nominals, focs, laws, drives, links, outages, lines, histories, filters, setpoints,
              period_ns, divider, substeps, steps, trace) -> None:
    """Every scenario i over ``steps`` current-loop periods from ``states[i]``; its samples into ``trace[i]``."""
    for i in prange(states.shape[0]):
        x, plant, nominal, foc = states[i:i + 1], plants[i:i + 1], nominals[i:i + 1], focs[i:i + 1]
        law, drive, link, speed_filter = laws[i:i + 1], drives[i:i + 1], links[i:i + 1], filters[i]
        outage, line, sent = outages[i], lines[i], histories[i]
        for k in range(steps + 1):
            row = k // divider
            desired = setpoints[i, row]  # X_d, theta_d, d theta_d / dt, d2 theta_d / dt2 (read at ticks)
            loop_period(k, x, (desired[0], desired[1], desired[2], desired[3]), trace[i, row], plant, nominal,
                        foc, law, drive, link, outage, line, sent, speed_filter, period_ns, divider, substeps)


def setpoints(setup, goals: Sequence, duration: float) -> np.ndarray:
    """What the law tracks at every position-loop sample [X_d, theta_d, d theta_d/dt, d2 theta_d/dt2]: the step to
    ``setup.target_position``, or the goals (sc_controller.goals.Goal, starting at 0) through the controller's own
    schedule, planned from the measured position at the first sample and held at the target once the profile
    has ended (as when the slider arrives: the setpoint then equals the profile's end to the last bit or two)."""
    if not goals:
        angle = crank_angle_for_slider(setup.target_position, setup.nominal, setup.branch_angle)
        return np.tile([setup.target_position, angle, 0.0, 0.0], (sample_count(setup.schedule, duration), 1))
    params = loop_parameters(setup)
    joints = loop_joints(initial_loop_state(setup), params.plant, params.drive)  # the first sample's, as the law's
    schedule = setup.schedule
    stamps = schedule.stamp_ns(np.arange(sample_count(schedule, duration)) * schedule.position_divider)
    lost = tuple(i for i, stamp in enumerate(stamps) if sample_lost(int(stamp), params.link, params.outages))
    return _planned(setup.nominal, setup.target_position, setup.branch_angle, setup.gains, setup.schedule, duration,
                    tuple(goals), joints.slider_position, joints.crank_angle, lost)


@functools.lru_cache(maxsize=256)
def _planned(nominal, hold: float, branch_angle: float, gains, schedule: StepSchedule, duration: float, goals: tuple,
             slider: float, angle: float, lost: tuple[int, ...] = ()) -> np.ndarray:
    """:func:`setpoints` of goals from what they depend on (read-only): scenarios that differ in what the planner does
    not see (the plant's load and forces, the sensors' noise, the FOC) plan once. ``slider`` [m], ``angle`` [rad]:
    the measured position at the first sample; ``lost``: the samples the link loses (the controller never sees
    them: the schedule does not step, the setpoint holds)."""
    from sc_controller.goals import GoalSchedule

    schedule_of_goals = GoalSchedule(nominal, pack(nominal), hold, branch_angle)
    for key, goal in enumerate(goals):
        refusal = schedule_of_goals.submit(key, goal, gains, branch_angle, None, None)
        if refusal is not None:
            raise ValueError(f"the goal {goal} is {refusal.message}")
    rows = []
    skipped = set(lost)
    for index, time in enumerate(times(schedule, duration)):
        if index in skipped:
            rows.append(rows[-1] if rows else (0.0, 0.0, 0.0, 0.0))  # (as the reference loop holds it)
            continue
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
    trace = np.zeros((len(setups), sample_count(schedule, duration), len(TRACE)))
    goals = goals if goals is not None else [()] * len(setups)
    desired = np.array([setpoints(s, g, duration) for s, g in zip(setups, goals, strict=True)])
    params = [loop_parameters(s) for s in setups]
    columns = list(zip(*params, strict=True))
    _simulate(np.concatenate([initial_loop_state(s) for s in setups]),
              *(np.concatenate(column) for column in columns[:-1]), _stacked(columns[-1]),
              _stacked([initial_delay_line(s) for s in setups]), _stacked([initial_sent_history(s) for s in setups]),
              np.array([s.speed_filter for s in setups]), desired,
              schedule.period_ns, schedule.position_divider, first.substeps, schedule.steps_for(duration), trace)
    return trace


def _stacked(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Per-scenario 2-D arrays (outage tables, delay lines) as one 3-D array, each padded with zero rows (an empty
    outage [0, 0); a delay line's free rows)."""
    rows = max(a.shape[0] for a in arrays)
    out = np.zeros((len(arrays), rows, arrays[0].shape[1]), dtype=arrays[0].dtype)
    for i, a in enumerate(arrays):
        out[i, :a.shape[0]] = a
    return out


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
