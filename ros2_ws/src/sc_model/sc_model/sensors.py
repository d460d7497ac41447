"""What the drive's sensors make of the state (the paper's bench: an encoder, a linear scale for the slider,
current sensors; the controller's speed from the encoder by a filtered difference). Pure, compiled kernels.

Defaults are ideal (resolution 0, no noise): the measurement is the state's, bit for bit. Otherwise

    encoder          the crank angle truncated to whole counts of 2 pi / encoder_resolution [rad]; the
                     electrical angle the FOC uses is P n times the counted angle (the same encoder)
    linear scale     the slider position truncated to whole steps of linear_scale_resolution [m]
    current sensors  each phase current plus seeded Gaussian noise of standard deviation current_noise [A]:
                     a Park-Miller generator (state in 1 .. 2^31 - 2, integer arithmetic exact in Python and
                     compiled alike), Box-Muller, one fixed number of draws per sample, seeded at a run's start
    speed            (the controller) a first-order filtered difference of the counted angle, time constant
                     speed_filter_time_constant [s]
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sc_model.kernel import kernel
from sc_model.motor import electrical_angle, wrap_angle
from sc_model.plant import DriveMeasurement, JointMeasurement

TWO_PI = 2.0 * math.pi
MODULUS = 2147483647  # 2^31 - 1 (Park-Miller "minimal standard")
MULTIPLIER = 48271


class SensorParams(NamedTuple):
    """The plant's sensors (plant_node parameters; 0 = ideal)."""

    encoder_resolution: int = 0  # counts per crank revolution
    linear_scale_resolution: float = 0.0  # [m]
    current_noise: float = 0.0  # standard deviation of each phase current's noise [A]
    noise_seed: int = 1


SENSOR_FIELDS = SensorParams._fields


def sensors_from_mapping(values: dict) -> SensorParams:
    """The sensor parameters among a node's ``values`` (the defaults for those absent)."""
    return SensorParams(*(type(default)(values.get(name, default)) for name, default in
                          zip(SENSOR_FIELDS, SensorParams(), strict=True)))


def is_ideal(sensors: SensorParams) -> bool:
    """True when every sensor is ideal (the measurements are the state's)."""
    return sensors.encoder_resolution <= 0 and sensors.linear_scale_resolution <= 0.0 and sensors.current_noise <= 0.0


def initial_noise_state(seed: int) -> int:
    """The generator's state at a run's start (1 .. MODULUS - 1)."""
    return seed % (MODULUS - 1) + 1


@kernel
def quantize(value: float, step: float) -> float:
    """``value`` truncated to whole ``step``s (step <= 0: ``value``)."""
    return value if step <= 0.0 else math.floor(value / step) * step


@kernel
def encoder_angle(theta: float, counts: int) -> float:
    """The crank angle an encoder of ``counts`` per revolution reads [rad] (counts <= 0: theta)."""
    return theta if counts <= 0 else quantize(theta, TWO_PI / counts)


@kernel
def _next(state: int) -> int:
    return (state * MULTIPLIER) % MODULUS


@kernel
def _gaussians(state: int) -> tuple[float, float, int]:
    """Two standard normal numbers (Box-Muller) and the next state."""
    first = _next(state)
    second = _next(first)
    radius = math.sqrt(-2.0 * math.log(first / MODULUS))
    angle = TWO_PI * (second / MODULUS)
    return radius * math.cos(angle), radius * math.sin(angle), second


@kernel
def measured_drive(m: DriveMeasurement, theta: float, counts: int, current_noise: float, noise_state: int,
                   packed) -> tuple[DriveMeasurement, int]:
    """What the drive's sensors report of ``m`` (the state's drive measurement at crank angle ``theta``), and the
    noise generator's next state. ``packed``: the plant's parameters (sc_model.kernel.pack: pole pairs, gear ratio)."""
    i_a, i_b, i_c, angle = m.i_a, m.i_b, m.i_c, m.electrical_angle
    if counts > 0:
        angle = wrap_angle(electrical_angle(encoder_angle(theta, counts), packed[0]))
    if current_noise > 0.0:
        g1, g2, noise_state = _gaussians(noise_state)
        g3, _, noise_state = _gaussians(noise_state)
        i_a, i_b, i_c = i_a + current_noise * g1, i_b + current_noise * g2, i_c + current_noise * g3
    return DriveMeasurement(i_a, i_b, i_c, angle, m.rotor_speed, m.torque), noise_state


@kernel
def measured_joints(j: JointMeasurement, counts: int, scale: float) -> JointMeasurement:
    """What the encoder and the linear scale report of ``j``."""
    return JointMeasurement(encoder_angle(j.crank_angle, counts), j.crank_speed, j.crank_torque,
                            quantize(j.slider_position, scale), j.slider_velocity, j.slider_force)


@kernel
def filtered_speed(angle: float, previous_angle: float, previous_speed: float, dt: float,
                   time_constant: float) -> float:
    """The speed from two successive angles [rad] ``dt`` [s] apart, first-order filtered (backward Euler) [rad/s]."""
    raw = (angle - previous_angle) / dt
    return previous_speed + dt / (time_constant + dt) * (raw - previous_speed)


class SpeedSample(NamedTuple):
    """The controller's speed filter after a sample."""

    time: float  # [s]; NaN before a run's first sample
    angle: float  # the measured crank angle [rad]
    speed: float  # the estimate [rad/s]


NO_SPEED_SAMPLE = SpeedSample(math.nan, 0.0, 0.0)  # before a run's first sample


@kernel
def speed_from_angle(previous: SpeedSample, time: float, angle: float, time_constant: float) -> SpeedSample:
    """The controller's speed estimate at ``time`` [s] from the measured ``angle`` [rad] and the ``previous``
    sample's (:data:`NO_SPEED_SAMPLE` at a run's first sample: at rest, 0 rad/s), as the filter's new sample."""
    if math.isnan(previous.time):
        return SpeedSample(time, angle, 0.0)
    return SpeedSample(time, angle, filtered_speed(angle, previous.angle, previous.speed, time - previous.time,
                                                   time_constant))


@kernel
def crank_speed_estimate(previous: SpeedSample, time: float, angle: float, joint_speed: float,
                         time_constant: float) -> SpeedSample:
    """The crank speed the position law uses at ``time`` [s], as the filter's new sample: the joint's measured
    velocity ``joint_speed`` [rad/s] when ``time_constant`` is 0, else :func:`speed_from_angle` of the measured
    ``angle`` [rad]. position_controller_node and the closed loop's composition (sc_system.loop) call it."""
    if time_constant <= 0.0:
        return SpeedSample(time, angle, joint_speed)
    return speed_from_angle(previous, time, angle, time_constant)
