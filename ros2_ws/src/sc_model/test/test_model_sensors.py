"""The sensors (sc_model.sensors): ideal by default, an encoder's counts, a linear scale's steps, seeded current
noise that repeats and is standard normal, the filtered-difference speed."""

import math

import numpy as np
from sc_model.kernel import pack
from sc_model.plant import initial_state, measure_drive, measure_joints
from sc_model.sensors import (
    NO_SPEED_SAMPLE,
    SensorParams,
    _gaussians,
    encoder_angle,
    filtered_speed,
    initial_noise_state,
    is_ideal,
    measured_drive,
    measured_joints,
    quantize,
    sensors_from_mapping,
    speed_from_angle,
)
from sc_plant.config import load_node_config, load_plant_params

P = load_plant_params()
STATE = initial_state(4.7123)._replace(crank_speed=3.0, i_q=1.5)


def test_the_default_sensors_are_ideal_and_read_the_state_bit_for_bit():
    sensors = sensors_from_mapping(load_node_config())
    assert sensors == SensorParams() and is_ideal(sensors)
    j = measure_joints(STATE, P)
    assert measured_joints(j, 0, 0.0) == j
    m = measure_drive(STATE, P)
    assert measured_drive(m, STATE.crank_angle, 0, 0.0, 5, pack(P)) == (m, 5)


def test_an_encoder_and_a_linear_scale_truncate_to_their_steps():
    counts = 2000
    angle = encoder_angle(4.7123, counts)
    step = 2 * math.pi / counts
    assert angle <= 4.7123 < angle + step and abs(angle / step - round(angle / step)) < 1e-9
    assert quantize(0.34312, 1e-4) == math.floor(0.34312 / 1e-4) * 1e-4 and quantize(0.34312, 0.0) == 0.34312
    j = measured_joints(measure_joints(STATE, P), counts, 1e-5)
    assert j.crank_angle == angle and j.slider_position == quantize(measure_joints(STATE, P).slider_position, 1e-5)
    m = measured_drive(measure_drive(STATE, P), STATE.crank_angle, counts, 0.0, 1, pack(P))[0]
    assert m.electrical_angle == (P.pole_pairs * P.gear_ratio * angle) % (2 * math.pi)


def test_the_current_noise_repeats_from_its_seed_and_is_standard_normal():
    state, draws = initial_noise_state(7), []
    for _ in range(20000):
        a, b, state = _gaussians(state)
        draws += [a, b]
    draws = np.array(draws)
    assert abs(draws.mean()) < 0.02 and abs(draws.std() - 1.0) < 0.02
    assert abs(np.corrcoef(draws[:-1], draws[1:])[0, 1]) < 0.02  # successive draws uncorrelated
    m = measure_drive(STATE, P)
    first = measured_drive(m, STATE.crank_angle, 0, 0.1, initial_noise_state(7), pack(P))
    again = measured_drive(m, STATE.crank_angle, 0, 0.1, initial_noise_state(7), pack(P))
    other = measured_drive(m, STATE.crank_angle, 0, 0.1, initial_noise_state(8), pack(P))
    assert first == again and first[0] != other[0] and first[0].i_a != m.i_a
    assert first[0].electrical_angle == m.electrical_angle


def test_the_filtered_difference_speed_follows_a_constant_speed():
    sample = NO_SPEED_SAMPLE
    for k in range(2000):
        t = k * 1e-3
        sample = speed_from_angle(sample, t, 2.0 * t, 0.005)
        if k == 0:
            assert sample == (0.0, 0.0, 0.0)  # a run's first sample: at rest
    assert abs(sample.speed - 2.0) < 1e-9 and sample.time == t
    assert filtered_speed(1.0, 0.0, 0.0, 1.0, 0.0) == 1.0  # no filter: the difference


def test_the_law_takes_the_joint_speed_without_a_filter_and_the_filtered_difference_with_one():
    from sc_model.sensors import NO_SPEED_SAMPLE, crank_speed_estimate, speed_from_angle

    assert crank_speed_estimate(NO_SPEED_SAMPLE, 0.001, 0.5, 12.5, 0.0).speed == 12.5
    first = crank_speed_estimate(NO_SPEED_SAMPLE, 0.001, 0.5, 12.5, 0.002)
    assert first == speed_from_angle(NO_SPEED_SAMPLE, 0.001, 0.5, 0.002) and first.speed == 0.0
    second = crank_speed_estimate(first, 0.002, 0.51, 12.5, 0.002)
    assert second == speed_from_angle(first, 0.002, 0.51, 0.002) and 0.0 < second.speed < 10.0
