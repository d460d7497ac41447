"""Robust and adaptive computed-torque position control of the crank (paper sections 3 and 4): the terms.

    e = theta - theta_d,  S = de/dt + lambda_e e                      (eqns 29-30)
    theta_ddot_ref = theta_ddot_d - lambda_e de/dt                   (eqn 31; a step: theta_dot_d = theta_ddot_d = 0)
    nominal model theta'' = f_n + G_n u + W_n, u = iq*               (eqns 22-23)
    alpha = 1/G_n, beta = -1/G_n, gamma = -W_n/G_n                    (eqns 35-37)
    robust:   u = alpha theta_ddot_ref + beta f_n + gamma - K S       (eqn 38)
    adaptive: u = alpha theta_ddot_ref + beta_hat f_n + gamma_hat - K S         (eqn 42)
              d beta_hat/dt = -eta_beta sgn(alpha) S f_n,  d gamma_hat/dt = -eta_gamma sgn(alpha) S
                                                                      (eqns 48-49)
The nominal model is the plant's own :func:`crank_dynamics` with the nominal parameters (compiled). The law of a
sample (which law, its memory, the switches, the anti-windup): sc_controller.laws.position.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sc_model.kernel import kernel
from sc_model.mechanism import crank_dynamics


class NominalModel(NamedTuple):
    """theta'' = f_n + G_n u + W_n at one state (eqn 23)."""

    f_n: float  # [rad/s^2]
    g_n: float  # [rad/(s^2 A)]
    w_n: float  # [rad/s^2]


@kernel
def nominal_model(theta: float, theta_dot: float, nominal: np.ndarray) -> NominalModel:
    """f_n, G_n = n Kt / J_n, W_n = F_f,n x_B' / J_n from the plant's physics with the nominal parameters
    (``nominal``: sc_model.plant.pack of them)."""
    p = nominal[0]
    dyn = crank_dynamics(theta, theta_dot, p)
    return NominalModel(dyn.f, dyn.g * p.torque_constant, dyn.w)


@kernel
def computed_torque_command(alpha: float, theta_ddot_ref: float, beta_hat: float, gamma_hat: float, f_n: float,
                            k_gain: float, sliding_surface: float) -> float:
    """u = alpha theta_ddot_ref + beta_hat f_n + gamma_hat - K S [A] (eqn 42; with beta, gamma: eqn 38)."""
    return alpha * theta_ddot_ref + beta_hat * f_n + gamma_hat - k_gain * sliding_surface


@kernel
def adapted_estimates(beta_hat: float, gamma_hat: float, sliding_surface: float, f_n: float, dt: float,
                      alpha: float, eta_beta: float, eta_gamma: float) -> tuple[float, float]:
    """beta_hat, gamma_hat after ``dt`` [s] of eqns 48-49 with the previous sample's S [rad/s] and f_n [rad/s^2]."""
    sign_alpha = math.copysign(1.0, alpha)
    return (beta_hat - dt * eta_beta * sign_alpha * sliding_surface * f_n,
            gamma_hat - dt * eta_gamma * sign_alpha * sliding_surface)
