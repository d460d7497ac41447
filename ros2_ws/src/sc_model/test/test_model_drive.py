"""The drive's blocks of one period (sc_model.drive) on their own: the latch, the sensors, the delay, the stage."""

import math

import pytest
from sc_model.drive import NO_JOINTS, drive_advance, drive_config, drive_sample
from sc_model.kernel import pack
from sc_model.plant import PlantState, advance, measure_drive, measure_joints
from sc_model.protection import FAULT_COMMAND_TIMEOUT, FAULT_NONE, FAULT_OVERCURRENT, SAFE_DUTIES
from sc_model.sensors import SensorParams
from sc_plant.config import load_plant_params

PLANT = load_plant_params()
PACKED = pack(PLANT)
MOVING = PlantState(0.3, 20.0, 0.1, 2.5)  # turning, 2.5 A on q
IDEAL = pack(drive_config(10.0, SensorParams(), False))


def test_ideal_sensors_report_the_state_and_joints_only_at_a_tick():
    true = measure_drive(MOVING, PLANT)
    at_tick = drive_sample(MOVING, true, FAULT_NONE, True, 7, IDEAL, PACKED)
    assert at_tick.drive == true and at_tick.joints == measure_joints(MOVING, PLANT)
    assert at_tick.noise_state == 7 and at_tick.fault == FAULT_NONE
    assert at_tick.peak_current == max(abs(true.i_a), abs(true.i_b), abs(true.i_c))
    assert drive_sample(MOVING, true, FAULT_NONE, False, 7, IDEAL, PACKED).joints == NO_JOINTS


@pytest.mark.parametrize("before, limit, after", [
    (FAULT_NONE, 10.0, FAULT_NONE),  # under the limit
    (FAULT_NONE, 1.0, FAULT_OVERCURRENT),  # beyond it: latched now
    (FAULT_OVERCURRENT, 10.0, FAULT_OVERCURRENT),  # latched stays latched with the cause gone (until a reset)
    (FAULT_COMMAND_TIMEOUT, 1.0, FAULT_COMMAND_TIMEOUT),  # the first cause is kept, never overwritten
])
def test_the_power_stage_latches_an_overcurrent(before, limit, after):
    config = pack(drive_config(limit, SensorParams(), False))
    assert drive_sample(MOVING, measure_drive(MOVING, PLANT), before, False, 1, config, PACKED).fault == after


def test_sensors_quantize_and_draw_noise_once_per_sample():
    sensors = SensorParams(encoder_resolution=1024, linear_scale_resolution=1e-3, current_noise=0.05, noise_seed=3)
    config = pack(drive_config(10.0, sensors, False))
    true = measure_drive(MOVING, PLANT)
    first = drive_sample(MOVING, true, FAULT_NONE, True, 3, config, PACKED)
    assert first.noise_state != 3 and first.drive.i_a != true.i_a
    assert first.joints.crank_angle == math.floor(MOVING.crank_angle / (2 * math.pi / 1024)) * (2 * math.pi / 1024)
    assert first.joints.slider_position == pytest.approx(round(first.joints.slider_position / 1e-3) * 1e-3, abs=1e-12)
    again = drive_sample(MOVING, true, FAULT_NONE, True, 3, config, PACKED)
    assert again == first  # a pure function of its inputs: the same seed state, the same draw


@pytest.mark.parametrize("delay, fault, applied, kept", [
    (False, FAULT_NONE, "now", "old"),  # the answer to sample k over [t_k, t_k+1)
    (True, FAULT_NONE, "old", "now"),  # the actuation delay: the answer to k-1, this one kept
    (False, FAULT_OVERCURRENT, "safe", "old"),  # tripped: zero voltage
    (True, FAULT_OVERCURRENT, "safe", "now"),
])
def test_drive_advance_applies_the_delayed_answer_and_zero_voltage_when_tripped(delay, fault, applied, kept):
    duties = {"now": (0.9, 0.2, 0.4), "old": (0.3, 0.6, 0.5), "safe": SAFE_DUTIES}
    config = pack(drive_config(10.0, SensorParams(), delay))
    state, v_abc, true, delayed = drive_advance(MOVING, duties["now"], duties["old"], fault, 2e-4, 2, config, PACKED)
    expected, expected_v = advance(MOVING, duties[applied], 2e-4, 2, PLANT)
    assert (state, v_abc, delayed) == (expected, expected_v, duties[kept])
    assert true == measure_drive(expected, PLANT)


@pytest.mark.parametrize("delay", [False, True])
def test_plant_nodes_period_in_place_is_the_two_blocks_bit_for_bit(delay):
    """drive_period (plant_node's one compiled call) = drive_advance then drive_sample, over periods that trip the
    stage, with noisy sensors and the actuation delay; drive_step + drive_remeasure + drive_publish alike."""
    import numpy as np
    from sc_model.drive import (
        DRIVE_STATE_FIELDS,
        FAULT,
        JOINT_FIELDS,
        PEAK_CURRENT,
        PUBLISHED_SIZE,
        TRUE_CURRENTS,
        drive_memory,
        drive_period,
        drive_publish,
        drive_remeasure,
        drive_step,
    )

    sensors = SensorParams(encoder_resolution=4096, linear_scale_resolution=1e-5, current_noise=0.02, noise_seed=5)
    config = pack(drive_config(3.0, sensors, delay))  # trips within the periods below
    state, true, delayed, noise, fault = MOVING, measure_drive(MOVING, PLANT), SAFE_DUTIES, 11, FAULT_NONE
    memory, published = pack(drive_memory(state, true, noise)), np.zeros(PUBLISHED_SIZE)
    trips = 0
    for k in range(40):
        duties = (0.5 + 0.4 * math.sin(k), 0.5, 0.5 - 0.4 * math.sin(k))
        tick = k % 5 == 0
        state, v_abc, true, delayed = drive_advance(state, duties, delayed, fault, 2e-4, 2, config, PACKED)
        sample = drive_sample(state, true, fault, tick, noise, config, PACKED)
        if k % 7 == 3:  # the slow path of a parameter change (the same parameters here)
            drive_step(memory, duties, fault, 2e-4, 2, config, PACKED, published)
            drive_remeasure(memory, PACKED)
            drive_publish(memory, fault, tick, config, PACKED, published)
        else:
            drive_period(memory, duties, fault, tick, 2e-4, 2, config, PACKED, published)
        values = published.tolist()
        d = sample.drive
        assert values[DRIVE_STATE_FIELDS] == [d.i_a, d.i_b, d.i_c, d.electrical_angle, d.rotor_speed,
                                              PLANT.dc_bus_voltage, *v_abc, d.torque]
        assert values[JOINT_FIELDS] == list(sample.joints)
        assert (values[PEAK_CURRENT], int(values[FAULT])) == (sample.peak_current, sample.fault)
        assert values[TRUE_CURRENTS] == [true.i_a, true.i_b, true.i_c]
        assert int(memory[0]["noise_state"]) == sample.noise_state
        noise, trips = sample.noise_state, trips + (sample.fault != fault)
        fault = sample.fault
    assert trips == 1 and fault == FAULT_OVERCURRENT
