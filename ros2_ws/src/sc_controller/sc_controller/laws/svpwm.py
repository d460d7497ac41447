"""Space-vector PWM by min-max zero-sequence injection (equivalent to the SVM sector method)."""

from __future__ import annotations

from sc_model.kernel import kernel
from sc_model.transforms import inverse_clarke


@kernel
def space_vector_duties(v_alpha: float, v_beta: float, dc_bus_voltage: float) -> tuple[float, float, float]:
    """Duty cycles in [0, 1] that make the average-value inverter apply (v_alpha, v_beta) [V].

    The zero-sequence voltage -(max + min)/2 centres the three phase references; in the
    linear range |v| <= Vdc/sqrt(3) the duties stay inside [0, 1], beyond it they are clipped.
    """
    v_a, v_b, v_c = inverse_clarke(v_alpha, v_beta)
    v_zero = -0.5 * (max(v_a, v_b, v_c) + min(v_a, v_b, v_c))
    return (_duty(v_a, v_zero, dc_bus_voltage), _duty(v_b, v_zero, dc_bus_voltage), _duty(v_c, v_zero, dc_bus_voltage))


@kernel
def _duty(v: float, v_zero: float, dc_bus_voltage: float) -> float:
    """One phase's duty cycle, clipped to [0, 1]."""
    return min(1.0, max(0.0, 0.5 + (v + v_zero) / dc_bus_voltage))
