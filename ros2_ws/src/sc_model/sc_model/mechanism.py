"""Slider-crank mechanism: kinematics, generalised inertia and the reduced equation of motion.

Paper section 2.2 and appendix (eqns 18/19, 59, 83). Crank angle theta is measured from the
slider axis (+x); the slider pin B moves on the x axis. With k = r/l, s = sin theta,
c = cos theta and D = sqrt(1 - k^2 s^2):

    x_B(theta)  = r c + l D                      slider pin position
    X           = x_B + l'                       slider position as the paper plots it
    x_B'(theta) = -r s (1 + k c / D)             d x_B / d theta

The motion of the reduced system (one generalised co-ordinate theta) is

    J(theta) theta'' + 1/2 J'(theta) theta'^2 + n^2 Bm theta' = n tau_e + (F_E + F_f) x_B'

which :func:`crank_dynamics` returns in the paper's affine form theta'' = f + g tau_e + w
(eqn 22), so that the plant and the controllers' nominal model share every term.
Functions take plain floats and :class:`PlantParams`; those run at every step are compiled kernels
(:mod:`sc_model.kernel`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sc_model.kernel import kernel
from sc_model.params import PlantParams

TWO_PI = 2.0 * math.pi


class SliderKinematics(NamedTuple):
    """Slider pin position and its first two derivatives with respect to theta, and the terms they are made of
    (the inertia reuses them: each transcendental function of theta once per evaluation)."""

    x_b: float  # x_B [m]
    dx_b: float  # x_B' [m/rad]
    d2x_b: float  # x_B'' [m/rad^2]
    s: float  # sin theta
    c: float  # cos theta
    d: float  # D = sqrt(1 - k^2 s^2)


@kernel
def slider_total_mass(p: PlantParams) -> float:
    """m3 plus the added load [kg]."""
    return p.slider_mass + p.load_mass


@kernel
def slider_kinematics(theta: float, p: PlantParams) -> SliderKinematics:
    """x_B, dx_B/dtheta and d2x_B/dtheta2 at crank angle ``theta`` [rad] (eqn 59 solved for B)."""
    r, l = p.crank_pin_radius, p.rod_length
    k = r / l
    s, c = math.sin(theta), math.cos(theta)
    d = math.sqrt(1.0 - k * k * s * s)
    x_b = r * c + l * d
    dx_b = -r * s * (1.0 + k * c / d)
    d2x_b = -r * c - r * k * ((c * c - s * s) / d + k * k * s * s * c * c / (d * d * d))
    return SliderKinematics(x_b, dx_b, d2x_b, s, c, d)


@kernel
def slider_position(theta: float, p: PlantParams) -> float:
    """Slider position X = x_B + l' [m] at crank angle ``theta`` [rad]."""
    return slider_kinematics(theta, p).x_b + p.slider_offset


class Inertia(NamedTuple):
    """Generalised inertia about the crank axis and its derivative."""

    J: float  # J(theta) [kg m^2]
    dJ: float  # dJ/dtheta [kg m^2/rad]


@kernel
def generalised_inertia(theta: float, p: PlantParams) -> Inertia:
    """J(theta) and its analytic derivative J'(theta) (docs/model.md, section 1)."""
    return inertia_terms(p, slider_kinematics(theta, p))


@kernel
def inertia_terms(p: PlantParams, kin: SliderKinematics) -> Inertia:
    """J(theta) and J'(theta) given ``kin`` = slider_kinematics(theta).

    J = m1 R^2/2 + n^2 Jm + m2 [((x_B' - r s)/2)^2 + (r c/2)^2] + I2 (k c/D)^2 + m3 x_B'^2,
    with I2 = m2 l^2 / 12 and m3 including the load mass.
    """
    r, l = p.crank_pin_radius, p.rod_length
    k = r / l
    s, c, d = kin.s, kin.c, kin.d
    m2, m3 = p.rod_mass, slider_total_mass(p)
    i2 = m2 * l * l / 12.0
    # Rod centre velocity per unit crank rate (u, v) and rod rate per unit crank rate w.
    u = 0.5 * (kin.dx_b - r * s)
    v = 0.5 * r * c
    w = k * c / d
    du = 0.5 * (kin.d2x_b - r * c)
    dv = -0.5 * r * s
    dw = -k * s * (1.0 - k * k) / (d * d * d)
    n = p.gear_ratio
    J = (
        0.5 * p.crank_mass * p.crank_disc_radius**2
        + n * n * p.rotor_inertia
        + m2 * (u * u + v * v)
        + i2 * w * w
        + m3 * kin.dx_b * kin.dx_b
    )
    dJ = 2.0 * m2 * (u * du + v * dv) + 2.0 * i2 * w * dw + 2.0 * m3 * kin.dx_b * kin.d2x_b
    return Inertia(J, dJ)


@kernel
def slider_friction_force(slider_velocity: float, p: PlantParams) -> float:
    """Dry friction on the slider F_f = -mu m3 g tanh(v / v_eps) [N], opposing ``slider_velocity`` [m/s].

    The tanh regularisation of sgn() keeps the ODE smooth; v_eps = ``friction_velocity``.
    """
    return -p.friction_coefficient * slider_total_mass(p) * p.gravity * math.tanh(slider_velocity / p.friction_velocity)


class CrankDynamics(NamedTuple):
    """The reduced equation of motion in affine form: theta'' = f + g tau_e + w (eqn 22)."""

    f: float  # -(1/2 J' theta'^2 + n^2 Bm theta') / J [rad/s^2]
    g: float  # n / J, acceleration per N m of motor torque [rad/(s^2 N m)]
    w: float  # (F_E + F_f) x_B' / J, slider forces [rad/s^2]
    dx_b: float  # x_B' [m/rad], for the caller's use


@kernel
def crank_dynamics(theta: float, theta_dot: float, p: PlantParams) -> CrankDynamics:
    """Terms of theta'' = f + g tau_e + w at (theta [rad], theta_dot [rad/s]) (eqns 18/19).

    ``p.external_force`` is F_E; the friction F_f follows the slider velocity x_B' theta_dot.
    The controllers' nominal model calls this with the nominal parameters (F_E = 0).
    """
    kin = slider_kinematics(theta, p)
    inertia = inertia_terms(p, kin)
    dx_b = kin.dx_b
    n = p.gear_ratio
    bias = 0.5 * inertia.dJ * theta_dot * theta_dot + n * n * p.rotor_damping * theta_dot
    slider_force = p.external_force + slider_friction_force(dx_b * theta_dot, p)
    inv_j = 1.0 / inertia.J
    return CrankDynamics(-bias * inv_j, n * inv_j, slider_force * dx_b * inv_j, dx_b)


@kernel
def kinetic_energy(theta: float, theta_dot: float, p: PlantParams) -> float:
    """Kinetic energy of mechanism and rotor, 1/2 J(theta) theta_dot^2 [J]."""
    return 0.5 * generalised_inertia(theta, p).J * theta_dot * theta_dot
