"""Reference-frame transforms of three-phase quantities (amplitude-invariant Clarke, Park).

abc -> alpha beta (Clarke) -> d q (Park, rotor frame at electrical angle theta_e) and back.
With the amplitude-invariant scaling, power is 3/2 (v_alpha i_alpha + v_beta i_beta) and
3/2 (v_d i_d + v_q i_q). Used by the plant (inverter voltages in, phase currents out) and by
the FOC current loop: each transform is written once, here.
"""

from __future__ import annotations

import math

from sc_model.kernel import kernel

SQRT3 = math.sqrt(3.0)


@kernel
def clarke(a: float, b: float, c: float) -> tuple[float, float]:
    """Phase quantities (a, b, c) -> (alpha, beta); the zero-sequence part is dropped."""
    return ((2.0 * a - b - c) / 3.0, (b - c) / SQRT3)


@kernel
def inverse_clarke(alpha: float, beta: float) -> tuple[float, float, float]:
    """(alpha, beta) -> balanced phase quantities (a, b, c)."""
    return (alpha, -0.5 * alpha + 0.5 * SQRT3 * beta, -0.5 * alpha - 0.5 * SQRT3 * beta)


@kernel
def park(alpha: float, beta: float, theta_e: float) -> tuple[float, float]:
    """Stationary (alpha, beta) -> rotor frame (d, q) at electrical angle theta_e [rad]."""
    return park_at(alpha, beta, math.cos(theta_e), math.sin(theta_e))


@kernel
def park_at(alpha: float, beta: float, cos_e: float, sin_e: float) -> tuple[float, float]:
    """:func:`park` given cos theta_e and sin theta_e (a caller turning both ways at one angle computes them once)."""
    return (alpha * cos_e + beta * sin_e, -alpha * sin_e + beta * cos_e)


@kernel
def inverse_park(d: float, q: float, theta_e: float) -> tuple[float, float]:
    """Rotor frame (d, q) -> stationary (alpha, beta) at electrical angle theta_e [rad]."""
    return inverse_park_at(d, q, math.cos(theta_e), math.sin(theta_e))


@kernel
def inverse_park_at(d: float, q: float, cos_e: float, sin_e: float) -> tuple[float, float]:
    """:func:`inverse_park` given cos theta_e and sin theta_e."""
    return (d * cos_e - q * sin_e, d * sin_e + q * cos_e)
