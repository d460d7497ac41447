"""Measurement realism on the distributed system: an encoder, a linear scale, seeded current noise and the
controller's speed from the counted angle give the same run as the reference loop with the same sensors."""

from __future__ import annotations

import math

import numpy as np
from conftest import run_system
from sc_bag.bag_reader import Bag
from sc_runtime.cdr import decode_drive_state, decode_joint_state
from sc_system.reference_loop import make_setup, run_reference

SENSORS = {"encoder_resolution": 1024, "linear_scale_resolution": 1e-5, "current_noise": 0.05, "noise_seed": 3}


def test_a_run_with_realistic_sensors_equals_the_reference_loop_with_them(tmp_path):
    params = [f"plant.{name}={value!r}" for name, value in SENSORS.items()]
    result, _ = run_system(tmp_path, "--deployment", "composed", "--controller", "adaptive", "--case", "load",
                           "--duration", "1.0", *sum((["--param", p] for p in params), []),
                           "--param", "controller.speed_filter_time_constant=0.002")
    assert result.returncode == 0, result.stdout
    ref = run_reference(make_setup("adaptive", "load", SENSORS, {"speed_filter_time_constant": 0.002}), 1.0)
    joints = [decode_joint_state(m.data) for m in Bag(tmp_path).raw(["/joint_states"])]
    crank = np.array([j[2][0] for j in joints])
    slider = np.array([j[2][1] for j in joints])
    assert np.max(np.abs(crank - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs(slider - ref["slider_position"])) <= 1e-9
    step = 2 * math.pi / 1024
    assert np.max(np.abs(crank / step - np.round(crank / step))) < 1e-6  # whole counts
    assert np.max(np.abs(slider / 1e-5 - np.round(slider / 1e-5))) < 1e-6  # whole steps of the scale
    # The FOC saw noisy currents: the published ones are off a balanced three-phase set (i_a + i_b + i_c = 0).
    sums = [sum(decode_drive_state(m.data)[1][:3]) for m in Bag(tmp_path).raw(["/drive/state"])]
    assert 0.05 < np.std(sums) < 0.15  # three independent N(0, 0.05^2): the sum's deviation is 0.087 A
    ideal = run_reference(make_setup("adaptive", "load"), 1.0)
    assert np.max(np.abs(ref["iq_ref"] - ideal["iq_ref"])) > 0.01  # the sensors changed the run
