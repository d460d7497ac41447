#!/usr/bin/env python3
"""What one compiled call of the nodes' periods costs, NamedTuples in and out against numbers and arrays.

numba types every argument of every call and builds every NamedTuple it returns; a call of numbers and arrays, its
memory a packed record changed in place, skips most of that. This times, per call (the median of 5 repeats of
20 000 calls, after a warm-up), the blocks as the nodes called them before and the in-place calls they make now:

    plant_node    drive_advance + drive_sample (NamedTuples)   vs  drive_period (sc_model.drive)
    foc_node      current_loop (NamedTuples)                   vs  current_loop_in_place (sc_controller.laws.foc)
    controller    position_step (interpreted, compiled terms)  vs  position_law_in_place (sc_controller.laws.position)

    python scripts/kernel_calls.py          (after make setup; source env.sh)
"""

from __future__ import annotations

import statistics
import timeit

import numpy as np
from sc_controller.config import foc_gains, load_config, motor_model, nominal_params, position_gains
from sc_controller.laws.foc import FocMemory, current_loop, current_loop_in_place
from sc_controller.laws.gains import law_gains
from sc_controller.laws.position import NO_MEMORY, ControlOutput, position_law_in_place, position_step
from sc_model.drive import PUBLISHED_SIZE, drive_advance, drive_config, drive_memory, drive_period, drive_sample
from sc_model.kernel import pack
from sc_model.plant import PlantState, measure_drive
from sc_model.protection import SAFE_DUTIES
from sc_model.sensors import SensorParams
from sc_plant.config import load_plant_params

CALLS, REPEATS = 20_000, 5


def per_call(function) -> float:
    """Median time of one call [us]."""
    function()
    return statistics.median(timeit.repeat(function, number=CALLS, repeat=REPEATS)) / CALLS * 1e6


def main() -> None:
    plant = load_plant_params()
    packed, config = pack(plant), pack(drive_config(10.0, SensorParams(), False))
    state = PlantState(0.3, 20.0, 0.1, 2.5)
    true = measure_drive(state, plant)
    duties = (0.6, 0.5, 0.4)
    memory, published = pack(drive_memory(state, true, 1)), np.zeros(PUBLISHED_SIZE)

    def plant_before():
        new, _, m, _ = drive_advance(state, duties, SAFE_DUTIES, 0, 2e-4, 2, config, packed)
        drive_sample(new, m, 0, False, 1, config, packed)

    def plant_now():
        drive_period(memory, duties, 0, False, 2e-4, 2, config, packed, published)

    foc = load_config("foc_node")
    gains = pack(foc_gains(foc, motor_model(foc)))
    record, out = pack(FocMemory(0.1, 0.2, 0.01, 0.02, False, 0.0)), np.zeros(3)
    foc_memory = FocMemory(0.1, 0.2, 0.01, 0.02, False, 0.0)

    def foc_before():
        current_loop((1.0, -0.5, -0.5), 0.3, 40.0, 300.0, 2.0, 0.0, 2e-4, False, gains, foc_memory)

    def foc_now():
        current_loop_in_place(1.0, -0.5, -0.5, 0.3, 40.0, 300.0, 2.0, 0.0, 2e-4, False, gains, record, out)

    controller = load_config("position_controller_node")
    position = position_gains(controller)
    nominal_packed = pack(nominal_params(controller))
    _, law_memory = position_step(0.1, 1.0, 0.0, 0.2, position, nominal_packed, None)
    law_record, law_out, law_packed = pack(law_memory), np.zeros(len(ControlOutput._fields)), pack(law_gains(position))
    assert pack(NO_MEMORY).dtype == law_record.dtype

    def controller_before():
        position_step(0.1, 1.0, 0.001, 0.2, position, nominal_packed, law_memory)

    def controller_now():
        position_law_in_place(0.1, 1.0, 0.001, 0.2, 0.0, 0.0, law_packed, nominal_packed, law_record, True, True,
                              law_out)

    print(f"{'node':<12} {'before [us]':>12} {'now [us]':>10}   (per call, median of {REPEATS} x {CALLS})")
    for name, before, now in (("plant_node", plant_before, plant_now), ("foc_node", foc_before, foc_now),
                              ("controller", controller_before, controller_now)):
        print(f"{name:<12} {per_call(before):12.2f} {per_call(now):10.2f}")


if __name__ == "__main__":
    main()
