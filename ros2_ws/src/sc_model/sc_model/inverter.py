"""Average-value model of the two-level voltage-source inverter (one PWM period).

Phase-to-neutral voltage of a star-connected load with an isolated neutral:
v_xn = Vdc (d_x - (d_a + d_b + d_c) / 3). The largest voltage vector this reaches without
over-modulation has magnitude Vdc / sqrt(3) (space-vector limit).
"""

from __future__ import annotations

import math

from sc_model.kernel import kernel


@kernel
def phase_voltages(duty_a: float, duty_b: float, duty_c: float, dc_bus_voltage: float) -> tuple[float, float, float]:
    """Phase-to-neutral voltages (v_a, v_b, v_c) [V] from duty cycles in [0, 1] and Vdc [V]."""
    common = (duty_a + duty_b + duty_c) / 3.0
    return (
        dc_bus_voltage * (duty_a - common),
        dc_bus_voltage * (duty_b - common),
        dc_bus_voltage * (duty_c - common),
    )


@kernel
def max_voltage(dc_bus_voltage: float) -> float:
    """Largest phase-voltage vector magnitude in the linear modulation range, Vdc/sqrt(3) [V]."""
    return dc_bus_voltage / math.sqrt(3.0)
