"""The closed loop is wired once (sc_system.loop.loop_period): the test iterates that one period function by
hand and holds the reference loop and the batch engine to it at every sample. (tests/test_closed_loop.py holds
the distributed runs to the reference loop, bit for bit.)"""

import numpy as np
import pytest
from sc_controller.goals import Goal
from sc_study.batch import TRACE, setpoints, simulate
from sc_system.loop import initial_delay_line, initial_loop_state, initial_sent_history, loop_parameters, loop_period
from sc_system.reference_loop import held_where_it_starts, make_setup, run_reference

DURATION = 0.3
SENSORS = {"encoder_resolution": 2048, "linear_scale_resolution": 1e-5, "current_noise": 0.02, "noise_seed": 5}


def _by_hand(setup, desired: np.ndarray) -> np.ndarray:
    """loop_period over DURATION, the setpoint of each tick from ``desired`` (rows: position-loop samples)."""
    schedule = setup.schedule
    x, params, line = initial_loop_state(setup), loop_parameters(setup), initial_delay_line(setup)
    sent = initial_sent_history(setup)
    trace = np.zeros((len(desired), len(TRACE)))
    for k in range(schedule.steps_for(DURATION) + 1):
        row = k // schedule.position_divider
        loop_period(k, x, tuple(desired[row]), trace[row], *params, line, sent, setup.speed_filter, schedule.period_ns,
                    schedule.position_divider, setup.substeps)
    return trace


SCENARIOS = {
    "the paper's step, adaptive": (make_setup("adaptive", "load"), ()),
    "every sensor, the speed filter and the actuation delay": (
        make_setup("robust", "load_disturbance", {**SENSORS, "actuation_delay": True},
                   {"speed_filter_time_constant": 0.002}), ()),
    "a trip of the power stage": (make_setup("adaptive", "nominal", {"drive_current_limit": 2.0}), ()),
    "a MoveSlider goal": (held_where_it_starts(make_setup("adaptive", "load", SENSORS)),
                          (Goal("point_to_point", 0.40, 0.2),)),
    "a late, lossy link with an outage": (make_setup("adaptive", "load", link_overrides={
        "latency": 0.003, "jitter": 0.002, "sample_loss": 0.1, "command_loss": 0.1, "outage_starts": (0.1,),
        "outage_ends": (0.13,), "seed": 3}), ()),
    "an outage that trips the drive's watchdog": (make_setup("cascade", "load", link_overrides={
        "outage_starts": (0.1, 0.25), "outage_ends": (0.12, 0.33)}), ()),
}


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_reference_loop_and_the_batch_are_the_one_period_function(name):
    setup, goals = SCENARIOS[name]
    desired = setpoints(setup, goals, DURATION)
    by_hand = _by_hand(setup, desired)
    reference = run_reference(setup, DURATION, goals)
    batch = simulate([setup], DURATION, [goals])[0]
    for j, column in enumerate(TRACE):
        if goals and column == "desired_position":  # planned ahead vs answered live: the last bit or two
            np.testing.assert_allclose(reference[column], by_hand[:, j], rtol=0, atol=1e-12)
            continue
        np.testing.assert_array_equal(reference[column], by_hand[:, j], err_msg=column)
    np.testing.assert_array_equal(batch, by_hand)
    if name == "a trip of the power stage":
        assert by_hand[-1, TRACE.index("fault")] == 2 and by_hand[0, TRACE.index("fault")] == 0
    if name == "an outage that trips the drive's watchdog":  # FAULT_COMMAND_TIMEOUT from 50 ms after 0.25 s
        fault = by_hand[:, TRACE.index("fault")]
        assert np.argmax(fault == 1) == 300 and fault[-1] == 1 and not fault[:300].any()


def test_scenarios_of_one_batch_each_keep_their_own_link():
    """A batch of scenarios whose links differ (delay lines and outage tables of their own sizes, padded)."""
    links = [{}, {"latency": 0.05, "jitter": 0.01}, {"sample_loss": 0.3, "outage_starts": (0.05, 0.1, 0.2),
                                                     "outage_ends": (0.06, 0.12, 0.21)}]
    setups = [make_setup("robust", "load", link_overrides=link) for link in links]
    batch = simulate(setups, DURATION)
    for setup, trace in zip(setups, batch, strict=True):
        assert np.array_equal(trace, _by_hand(setup, setpoints(setup, (), DURATION)))
    assert not np.array_equal(batch[0], batch[1]) and not np.array_equal(batch[0], batch[2])
