"""The whole plant as one dynamical system: state, derivative, RK4 integration, measurements.

State x = (theta, theta_dot, i_d, i_q). Input over one PWM period: the inverter's duty cycles,
held constant (zero-order hold), so the stationary-frame voltage (v_alpha, v_beta) is constant
while the rotor frame turns with theta. Every term comes from ``mechanism``, ``motor``,
``inverter`` and ``transforms``; this module only wires them (Drake-style: the derivative
here, the simulator in the node or the reference loop).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sc_model.inverter import phase_voltages
from sc_model.kernel import kernel
from sc_model.mechanism import crank_dynamics, slider_friction_force, slider_kinematics
from sc_model.motor import current_derivatives, electrical_angle, electromagnetic_torque, wrap_angle
from sc_model.params import PlantParams
from sc_model.transforms import clarke, inverse_clarke, inverse_park, park


class PlantState(NamedTuple):
    """State of the drive and mechanism."""

    crank_angle: float  # theta [rad]
    crank_speed: float  # theta_dot [rad/s]
    i_d: float  # d-axis stator current [A]
    i_q: float  # q-axis stator current [A]


def initial_state(crank_angle: float) -> PlantState:
    """At rest at ``crank_angle`` [rad], no current."""
    return PlantState(float(crank_angle), 0.0, 0.0, 0.0)


@kernel
def derivative(x: tuple[float, float, float, float], v_alpha: float, v_beta: float, p: PlantParams) -> tuple:
    """dx/dt for state x and stationary-frame voltage (v_alpha, v_beta) [V]."""
    theta, omega, i_d, i_q = x
    v_d, v_q = park(v_alpha, v_beta, electrical_angle(theta, p))
    omega_e = p.pole_pairs * p.gear_ratio * omega
    di_d, di_q = current_derivatives(i_d, i_q, v_d, v_q, omega_e, p)
    dyn = crank_dynamics(theta, omega, p)
    acc = dyn.f + dyn.g * electromagnetic_torque(i_d, i_q, p) + dyn.w
    return (omega, acc, di_d, di_q)


@kernel
def rk4_step(x: tuple, h: float, v_alpha: float, v_beta: float, p: PlantParams) -> tuple:
    """One classical fourth-order Runge-Kutta step of length h [s] of x' = derivative(x, v_alpha, v_beta, p)."""
    k1 = derivative(x, v_alpha, v_beta, p)
    k2 = derivative(_along(x, 0.5 * h, k1), v_alpha, v_beta, p)
    k3 = derivative(_along(x, 0.5 * h, k2), v_alpha, v_beta, p)
    k4 = derivative(_along(x, h, k3), v_alpha, v_beta, p)
    return (_weighted(x[0], h, k1[0], k2[0], k3[0], k4[0]), _weighted(x[1], h, k1[1], k2[1], k3[1], k4[1]),
            _weighted(x[2], h, k1[2], k2[2], k3[2], k4[2]), _weighted(x[3], h, k1[3], k2[3], k3[3], k4[3]))


@kernel
def _along(x: tuple, step: float, k: tuple) -> tuple:
    """x + step k, component by component."""
    return (x[0] + step * k[0], x[1] + step * k[1], x[2] + step * k[2], x[3] + step * k[3])


@kernel
def _weighted(xi: float, h: float, a: float, b: float, c: float, d: float) -> float:
    """RK4's weighted sum of the four slopes of one component."""
    return xi + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)


@kernel
def advance(
    state: PlantState, duties: tuple[float, float, float], period: float, substeps: int, p: PlantParams
) -> tuple[PlantState, tuple[float, float, float]]:
    """Integrate over one PWM period [s] with the duty cycles held; return (state, (v_a, v_b, v_c) [V])."""
    v_abc = phase_voltages(duties[0], duties[1], duties[2], p.dc_bus_voltage)
    v_alpha, v_beta = clarke(v_abc[0], v_abc[1], v_abc[2])
    h = period / substeps
    x = (state[0], state[1], state[2], state[3])
    for _ in range(substeps):
        x = rk4_step(x, h, v_alpha, v_beta, p)
    return PlantState(x[0], x[1], x[2], x[3]), v_abc


class DriveMeasurement(NamedTuple):
    """What the drive's sensors give at one sample (the DriveState message's physics)."""

    i_a: float  # [A]
    i_b: float  # [A]
    i_c: float  # [A]
    electrical_angle: float  # wrapped to [0, 2 pi) [rad]
    rotor_speed: float  # motor shaft speed n theta_dot [rad/s]
    torque: float  # electromagnetic torque tau_e [N m]


@kernel
def measure_drive(state: PlantState, p: PlantParams) -> DriveMeasurement:
    """Phase currents, encoder angle, rotor speed and torque of ``state`` (ideal sensors)."""
    theta_e = electrical_angle(state.crank_angle, p)
    i_alpha, i_beta = inverse_park(state.i_d, state.i_q, theta_e)
    i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
    return DriveMeasurement(
        i_a, i_b, i_c, wrap_angle(theta_e), p.gear_ratio * state.crank_speed,
        electromagnetic_torque(state.i_d, state.i_q, p),
    )


class JointMeasurement(NamedTuple):
    """The /joint_states content: crank_joint and slider_joint."""

    crank_angle: float  # theta [rad]
    crank_speed: float  # theta_dot [rad/s]
    crank_torque: float  # n tau_e at the crank [N m]
    slider_position: float  # X = x_B + l' [m]
    slider_velocity: float  # dX/dt [m/s]
    slider_force: float  # F_E + F_f on the slider [N]


@kernel
def measure_joints(state: PlantState, p: PlantParams) -> JointMeasurement:
    """Crank and slider positions, velocities and efforts of ``state``."""
    kin = slider_kinematics(state.crank_angle, p)
    slider_velocity = kin.dx_b * state.crank_speed
    return JointMeasurement(
        state.crank_angle,
        state.crank_speed,
        p.gear_ratio * electromagnetic_torque(state.i_d, state.i_q, p),
        kin.x_b + p.slider_offset,
        slider_velocity,
        p.external_force + slider_friction_force(slider_velocity, p),
    )


@kernel
def drive_of(state: PlantState, packed: np.ndarray) -> DriveMeasurement:
    """:func:`measure_drive` with packed parameters."""
    return measure_drive(state, packed[0])

