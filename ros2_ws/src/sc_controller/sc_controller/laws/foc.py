"""Field-oriented current control of the PM synchronous motor, in the order the signal flows.

measure (i_a, i_b, i_c, theta_e) -> Clarke -> Park -> dq PI with decoupling feed-forward ->
voltage-vector limit with anti-windup -> inverse Park -> space-vector PWM duties.

The PI integrators advance on the sample stamps: the integral at sample k adds
Ki (t_k - t_k-1) e_k-1, the classical forward-Euler PI, so the law needs no rate parameter.
Anti-windup is conditional integration: while the voltage vector is limited the integrators
hold (the reason: the integrator must not keep growing while the inverter cannot deliver more).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sc_model.inverter import max_voltage
from sc_model.kernel import kernel
from sc_model.transforms import clarke, inverse_park_at, park_at

from sc_controller.laws.gains import FocGains
from sc_controller.laws.svpwm import space_vector_duties


class FocMemory(NamedTuple):
    """State the current loop carries from one sample to the next."""

    integral_d: float = 0.0  # [V]
    integral_q: float = 0.0  # [V]
    error_d: float = 0.0  # e_d at the previous sample [A]
    error_q: float = 0.0  # e_q at the previous sample [A]
    saturated: bool = False  # voltage limited at the previous sample
    time: float = math.nan  # previous sample time [s]; nan before the first sample


AT_REST = FocMemory(0.0, 0.0, 0.0, 0.0, False, math.nan)  # the PI from rest (what compiled code builds)


class FocOutput(NamedTuple):
    """Duty cycles and the loop's internal signals of one sample."""

    duties: tuple[float, float, float]
    i_d: float  # measured [A]
    i_q: float  # measured [A]
    v_d: float  # applied (after the limit) [V]
    v_q: float  # [V]
    saturated: bool


@kernel
def foc_step(
    i_abc: tuple[float, float, float],
    electrical_angle: float,
    rotor_speed: float,
    dc_bus_voltage: float,
    iq_ref: float,
    id_ref: float,
    time: float,
    gains: FocGains,
    memory: FocMemory,
) -> tuple[FocOutput, FocMemory]:
    """One current-loop sample at ``time`` [s]: phase currents [A], theta_e [rad], omega_r [rad/s], Vdc [V]."""
    # Measure: Clarke and Park into the rotor frame.
    i_alpha, i_beta = clarke(i_abc[0], i_abc[1], i_abc[2])
    cos_e, sin_e = math.cos(electrical_angle), math.sin(electrical_angle)  # both ways at one angle
    i_d, i_q = park_at(i_alpha, i_beta, cos_e, sin_e)
    # PI integrators, forward Euler over the last sample interval, held while saturated.
    integral_d, integral_q = memory.integral_d, memory.integral_q
    if not math.isnan(memory.time) and not memory.saturated:
        dt = time - memory.time
        integral_d += gains.ki_d * dt * memory.error_d
        integral_q += gains.ki_q * dt * memory.error_q
    error_d, error_q = id_ref - i_d, iq_ref - i_q
    # Decoupling feed-forward of the dq voltage equations (eqns 1-2).
    omega_e = gains.pole_pairs * rotor_speed
    v_d = gains.kp_d * error_d + integral_d - omega_e * gains.q_inductance * i_q
    v_q = gains.kp_q * error_q + integral_q + omega_e * (gains.d_inductance * i_d + gains.magnet_flux)
    # Voltage-vector limit: the smaller of the configured limit and the inverter's Vdc/sqrt(3).
    limit = min(gains.voltage_limit, max_voltage(dc_bus_voltage))
    magnitude = math.hypot(v_d, v_q)
    saturated = magnitude > limit
    if saturated:
        v_d, v_q = v_d * limit / magnitude, v_q * limit / magnitude
    # Back to the stator frame and on to the inverter.
    v_alpha, v_beta = inverse_park_at(v_d, v_q, cos_e, sin_e)
    duties = space_vector_duties(v_alpha, v_beta, dc_bus_voltage)
    return (
        FocOutput(duties, i_d, i_q, v_d, v_q, saturated),
        FocMemory(integral_d, integral_q, error_d, error_q, saturated, time),
    )


@kernel
def current_loop(
    i_abc: tuple[float, float, float],
    electrical_angle: float,
    rotor_speed: float,
    dc_bus_voltage: float,
    iq_ref: float,
    id_ref: float,
    time: float,
    power_stage_fault: bool,
    gains: np.ndarray,
    memory: FocMemory,
) -> tuple[FocOutput, FocMemory]:
    """The current loop's block of one period: :func:`foc_step` of the drive's sample at ``time`` [s], its PI held
    at rest while the sample says the power stage is off (``power_stage_fault``: no wind-up for the restart).
    ``gains``: FocGains packed (sc_model.kernel.pack). foc_node and the closed loop's composition (sc_system.loop)
    call it."""
    if power_stage_fault:
        memory = AT_REST
    return foc_step(i_abc, electrical_angle, rotor_speed, dc_bus_voltage, iq_ref, id_ref, time, gains[0], memory)


@kernel
def current_loop_in_place(i_a: float, i_b: float, i_c: float, electrical_angle: float, rotor_speed: float,
                          dc_bus_voltage: float, iq_ref: float, id_ref: float, time: float, power_stage_fault: bool,
                          gains: np.ndarray, memory: np.ndarray, duties: np.ndarray) -> None:
    """:func:`current_loop` as foc_node runs it: its memory a packed :class:`FocMemory` record, advanced in place,
    and the duties written into ``duties`` (3 floats). A compiled call that takes NamedTuples and returns them costs
    ~4 us here, one of numbers and arrays ~1 us."""
    r = memory[0]
    out, new = current_loop((i_a, i_b, i_c), electrical_angle, rotor_speed, dc_bus_voltage, iq_ref, id_ref, time,
                            power_stage_fault, gains,
                            FocMemory(r.integral_d, r.integral_q, r.error_d, r.error_q, r.saturated, r.time))
    r.integral_d, r.integral_q, r.error_d, r.error_q = new.integral_d, new.integral_q, new.error_d, new.error_q
    r.saturated, r.time = new.saturated, new.time
    duties[0], duties[1], duties[2] = out.duties
