"""The drive's blocks of one current-loop period: its sample (the power stage's protection and the sensors)
and its advance (the actuation delay, the power stage and the plant). Compiled kernels, no ROS.

plant_node runs them (it adds only ports, parameters and time), and the closed loop's one composition
(sc_system.loop) wires them with the FOC's and the position law's blocks; the reference loop and the batch
engine iterate that composition. Period k:

    drive_sample(x_k)                 the peak phase current; an over-current latches FAULT_OVERCURRENT (a latched
                                      fault is kept until a reset); what the current sensors and the encoder
                                      report (sc_model.sensors: the trip sees the true currents); at a position tick
                                      what the encoder and the linear scale report of the joints
    drive_advance(x_k, duties)        the duties held over [t_k, t_k+1): the ones answering sample k, or with the
                                      actuation delay the ones answering k-1 (none before t_0: SAFE_DUTIES); zero
                                      voltage (SAFE_DUTIES) while a fault is latched; RK4 over the period, and the
                                      true drive measurement of x_k+1
"""

from __future__ import annotations

from typing import NamedTuple

from sc_model.kernel import kernel
from sc_model.plant import DriveMeasurement, JointMeasurement, PlantState, advance, measure_drive, measure_joints
from sc_model.protection import FAULT_NONE, FAULT_OVERCURRENT, SAFE_DUTIES, overcurrent, peak_phase_current
from sc_model.sensors import SensorParams, measured_drive, measured_joints


class DriveConfig(NamedTuple):
    """What the drive's blocks take besides the plant's parameters (plant_node's parameters)."""

    drive_current_limit: float  # over-current trip: peak phase current [A]
    encoder_resolution: int  # counts per crank revolution, 0 = ideal
    linear_scale_resolution: float  # [m], 0 = ideal
    current_noise: float  # standard deviation of each phase current's noise [A], 0 = none
    actuation_delay: bool  # apply the duties answering sample k over [t_k+1, t_k+2)


def drive_config(drive_current_limit: float, sensors: SensorParams, actuation_delay: bool) -> DriveConfig:
    """The drive's configuration from its parameters."""
    return DriveConfig(float(drive_current_limit), int(sensors.encoder_resolution),
                       float(sensors.linear_scale_resolution), float(sensors.current_noise), bool(actuation_delay))


class DriveSample(NamedTuple):
    """What the drive publishes of sample k, and its protection's state after it."""

    drive: DriveMeasurement  # what the current sensors and the encoder report (/drive/state)
    joints: JointMeasurement  # what the encoder and the linear scale report (/joint_states; zeros off a tick)
    peak_current: float  # max |i_a|, |i_b|, |i_c| of the true currents [A]
    fault: int  # the latched fault after this sample (FAULT_OVERCURRENT if it tripped now)
    noise_state: int  # the current sensors' noise generator after this sample


NO_JOINTS = JointMeasurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # off a position tick


@kernel
def drive_sample(state: PlantState, true_drive: DriveMeasurement, fault: int, position_tick: bool,
                 noise_state: int, config, plant) -> DriveSample:
    """Sample k of the drive: ``state`` x_k, ``true_drive`` its measurement by ideal sensors, ``fault`` the code
    latched before it. ``config``: DriveConfig and ``plant``: PlantParams, both packed (sc_model.kernel.pack)."""
    c = config[0]
    currents = (true_drive.i_a, true_drive.i_b, true_drive.i_c)
    if fault == FAULT_NONE and overcurrent(currents, c.drive_current_limit):
        fault = FAULT_OVERCURRENT  # latched: kept until a reset, never overwritten by another cause
    measured, noise_state = measured_drive(true_drive, state.crank_angle, c.encoder_resolution, c.current_noise,
                                           noise_state, plant)
    joints = NO_JOINTS
    if position_tick:
        joints = measured_joints(measure_joints(state, plant[0]), c.encoder_resolution, c.linear_scale_resolution)
    return DriveSample(measured, joints, peak_phase_current(currents), fault, noise_state)


@kernel
def drive_advance(state: PlantState, duties: tuple[float, float, float], delayed: tuple[float, float, float],
                  fault: int, period: float, substeps: int, config, plant
                  ) -> tuple[PlantState, tuple[float, float, float], DriveMeasurement, tuple[float, float, float]]:
    """Period [t_k, t_k+1) [s] with ``duties`` answering sample k (``delayed``: the answer to k-1, kept under the
    actuation delay): (x_k+1, the phase voltages applied (v_a, v_b, v_c) [V], x_k+1's true drive measurement, the
    answer to keep for the next period)."""
    applied = duties
    if config[0].actuation_delay:
        applied, delayed = delayed, duties
    if fault != FAULT_NONE:
        applied = SAFE_DUTIES  # the power stage is off: zero phase voltage
    p = plant[0]
    new_state, v_abc = advance(state, applied, period, substeps, p)
    return new_state, v_abc, measure_drive(new_state, p), delayed


# -- plant_node's period, in place ------------------------------------------------------------------------------
# A compiled call that takes and returns NamedTuples costs ~4 us here (numba types and builds each one), one that
# takes arrays ~1 us: plant_node keeps the drive's memory in a packed record and has each period's published values
# written into an array, by one call of the same two blocks.

# The drive's state x_k and its true measurement: the head of the flat records of the drive's memory (DriveMemory) and
# the closed loop's (sc_system.loop.LoopState), by the same names, so that a block of them takes either record.
DRIVE_RECORD = [
    ("crank_angle", float),  # x_k: theta [rad]
    ("crank_speed", float),  # theta_dot [rad/s]
    ("i_d", float),  # [A]
    ("i_q", float),  # [A]
    ("i_a", float),  # x_k's true drive measurement: phase currents [A]
    ("i_b", float),
    ("i_c", float),
    ("electrical_angle", float),  # [rad]
    ("rotor_speed", float),  # [rad/s]
    ("torque", float),  # [N m]
]
DriveMemory = NamedTuple("DriveMemory", [
    *DRIVE_RECORD,
    ("delayed_a", float),  # the answer kept under the actuation delay (duty cycles)
    ("delayed_b", float),
    ("delayed_c", float),
    ("noise_state", int),  # the current sensors' noise generator
])
DriveMemory.__doc__ = "The drive's memory between two periods, flat (a record of :func:`sc_model.kernel.pack`)."


# What a period writes for plant_node to publish, in this order: /drive/state's ten float64 fields in message order
# (DRIVE_STATE_FIELDS: the measured drive, V_dc, the phase voltages applied over the period before it, the torque),
# what the encoder and the linear scale report at a position tick (JointMeasurement's fields; zeros off a tick), the
# peak phase current, the fault latched after the sample, and the true phase currents (the protection's).
DRIVE_STATE_FIELDS = slice(0, 10)
PHASE_VOLTAGES = slice(6, 9)  # (within them: v_a, v_b, v_c, which drive_step writes)
JOINT_FIELDS = slice(10, 16)
PEAK_CURRENT, FAULT = 16, 17
TRUE_CURRENTS = slice(18, 21)
PUBLISHED_SIZE = 21


def drive_memory(state: PlantState, true_drive: DriveMeasurement, noise_state: int) -> DriveMemory:
    """The drive's memory at x = ``state`` (``true_drive``: its measurement), no answer kept under the delay."""
    return DriveMemory(*state, *(float(v) for v in true_drive), *SAFE_DUTIES, int(noise_state))


@kernel
def drive_publish(memory, fault: int, position_tick: bool, config, plant, published) -> None:
    """:func:`drive_sample` of the memory's x_k into ``published`` (the layout above; the phase voltages,
    ``published[6:9]``, are left as they are); the noise generator advanced."""
    r = memory[0]
    sample = drive_sample(PlantState(r.crank_angle, r.crank_speed, r.i_d, r.i_q),
                          DriveMeasurement(r.i_a, r.i_b, r.i_c, r.electrical_angle, r.rotor_speed, r.torque),
                          fault, position_tick, r.noise_state, config, plant)
    r.noise_state = sample.noise_state
    d, j = sample.drive, sample.joints
    published[0], published[1], published[2], published[3], published[4] = (d.i_a, d.i_b, d.i_c, d.electrical_angle,
                                                                             d.rotor_speed)
    published[5], published[9] = plant[0].dc_bus_voltage, d.torque
    published[10], published[11], published[12] = j.crank_angle, j.crank_speed, j.crank_torque
    published[13], published[14], published[15] = j.slider_position, j.slider_velocity, j.slider_force
    published[16], published[17] = sample.peak_current, sample.fault
    published[18], published[19], published[20] = r.i_a, r.i_b, r.i_c


@kernel
def drive_step(memory, duties: tuple[float, float, float], fault: int, period: float, substeps: int, config, plant,
               published) -> None:
    """:func:`drive_advance` of the memory over [t_k, t_k+1) with ``duties`` answering sample k: the memory holds
    x_k+1 and its true measurement, ``published[6:9]`` the phase voltages applied [V]."""
    r = memory[0]
    state, v_abc, m, delayed = drive_advance(PlantState(r.crank_angle, r.crank_speed, r.i_d, r.i_q), duties,
                                             (r.delayed_a, r.delayed_b, r.delayed_c), fault, period, substeps,
                                             config, plant)
    r.crank_angle, r.crank_speed, r.i_d, r.i_q = state.crank_angle, state.crank_speed, state.i_d, state.i_q
    r.i_a, r.i_b, r.i_c, r.electrical_angle, r.rotor_speed, r.torque = (m.i_a, m.i_b, m.i_c, m.electrical_angle,
                                                                        m.rotor_speed, m.torque)
    r.delayed_a, r.delayed_b, r.delayed_c = delayed
    published[6], published[7], published[8] = v_abc


@kernel
def drive_period(memory, duties: tuple[float, float, float], fault: int, position_tick: bool, period: float,
                 substeps: int, config, plant, published) -> None:
    """The period [t_k, t_k+1) and sample k+1, as plant_node runs them when no parameter changes between the two:
    :func:`drive_step`, then :func:`drive_publish` (the same fault code for both)."""
    drive_step(memory, duties, fault, period, substeps, config, plant, published)
    drive_publish(memory, fault, position_tick, config, plant, published)


@kernel
def drive_remeasure(memory, plant) -> None:
    """The true drive measurement of the state in ``memory`` (a packed record that begins with DRIVE_RECORD: the
    drive's memory or the loop's) again, under new plant parameters (a change between two periods)."""
    r = memory[0]
    m = measure_drive(PlantState(r.crank_angle, r.crank_speed, r.i_d, r.i_q), plant[0])
    r.i_a, r.i_b, r.i_c, r.electrical_angle, r.rotor_speed, r.torque = (m.i_a, m.i_b, m.i_c, m.electrical_angle,
                                                                        m.rotor_speed, m.torque)
