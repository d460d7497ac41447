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
