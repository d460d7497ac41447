"""PM synchronous motor in the rotor reference frame (paper section 2.1, eqns 1-7).

    v_q = Rs i_q + Lq di_q/dt + omega_e (Ld i_d + lambda_m)
    v_d = Rs i_d + Ld di_d/dt - omega_e Lq i_q
    tau_e = 3/2 P [lambda_m i_q + (Ld - Lq) i_d i_q]
    omega_e = P omega_r,  omega_r = n theta_dot,  theta_e = P theta_r = P n theta
"""

from __future__ import annotations

import math

from sc_model.kernel import kernel
from sc_model.params import PlantParams

TWO_PI = 2.0 * math.pi


@kernel
def magnet_flux(p: PlantParams) -> float:
    """lambda_m = Kt / (1.5 P) [V s/rad] (paper eqn 5 with id = 0)."""
    return p.torque_constant / (1.5 * p.pole_pairs)


@kernel
def electrical_angle(theta: float, p: PlantParams) -> float:
    """theta_e = P n theta [rad], unwrapped (the encoder's angle, d axis on the magnet)."""
    return p.pole_pairs * p.gear_ratio * theta


@kernel
def wrap_angle(angle: float) -> float:
    """Angle wrapped to [0, 2 pi) [rad]."""
    return angle % TWO_PI


@kernel
def electromagnetic_torque(i_d: float, i_q: float, p: PlantParams) -> float:
    """tau_e = 3/2 P [lambda_m i_q + (Ld - Lq) i_d i_q] [N m] (eqn 5)."""
    return 1.5 * p.pole_pairs * (magnet_flux(p) * i_q + (p.d_inductance - p.q_inductance) * i_d * i_q)


@kernel
def current_derivatives(
    i_d: float, i_q: float, v_d: float, v_q: float, omega_e: float, p: PlantParams
) -> tuple[float, float]:
    """(di_d/dt, di_q/dt) [A/s] from the dq voltage equations (eqns 1-4); omega_e [rad/s]."""
    di_d = (v_d - p.stator_resistance * i_d + omega_e * p.q_inductance * i_q) / p.d_inductance
    di_q = (v_q - p.stator_resistance * i_q - omega_e * (p.d_inductance * i_d + magnet_flux(p))) / p.q_inductance
    return di_d, di_q


@kernel
def magnetic_energy(i_d: float, i_q: float, p: PlantParams) -> float:
    """Energy stored in the stator inductances, 3/2 * 1/2 (Ld i_d^2 + Lq i_q^2) [J]."""
    return 0.75 * (p.d_inductance * i_d * i_d + p.q_inductance * i_q * i_q)
