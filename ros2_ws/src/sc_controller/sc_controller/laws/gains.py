"""The gains and models the control laws take, as plain numbers: no compiled code here, so that the tools that
only check a setting (run_system before anything starts, the study's spec check) load no compiler
(numba's import and its first kernel cost ~1 s of a run's start).

    position laws (sc_controller.laws.position): PositionGains, their numbers-only LawGains
    current loop (sc_controller.laws.foc): FocGains, the motor model it is designed on, gains_from_bandwidth
"""

from __future__ import annotations

import math
from typing import NamedTuple

MODES = ("robust", "adaptive", "cascade")  # the position laws, by their code (the index)
ROBUST, ADAPTIVE, CASCADE = range(3)


class PositionGains(NamedTuple):
    """Gains and limits of the position law in force."""

    mode: str  # one of MODES
    lambda_e: float  # [1/s], eqn 30
    k_gain: float  # K [A s/rad], eqn 38
    eta_beta: float  # adaptation gain of beta_hat, eqn 48
    eta_gamma: float  # adaptation gain of gamma_hat, eqn 49
    current_limit: float  # |iq*| limit of the drive [A]
    mode_switch_fade: float = 0.1  # [s] over which a change of law fades in
    # The cascade's (the defaults here: none; a node's come from config/controller.yaml):
    cascade_kp: float = 0.0  # position gain [1/s]: omega* = theta_dot_d + kp (theta_d - theta)
    cascade_kv: float = 0.0  # the speed loop's proportional gain [A s/rad]
    cascade_ki: float = 0.0  # the speed loop's integral gain [A/rad]
    cascade_feedforward: bool = False  # add i_ff, the trajectory's current through the nominal model

    @property
    def law(self) -> int:
        """The law's code (ROBUST, ADAPTIVE, CASCADE): what :func:`sc_controller.laws.position.position_law` reads."""
        return MODES.index(self.mode)


class LawGains(NamedTuple):
    """The gains as compiled code takes them (the batch engine: a structured array's record of these fields)."""

    law: int
    lambda_e: float
    k_gain: float
    eta_beta: float
    eta_gamma: float
    current_limit: float
    mode_switch_fade: float
    cascade_kp: float
    cascade_kv: float
    cascade_ki: float
    cascade_feedforward: bool


def law_gains(gains: PositionGains) -> LawGains:
    """The gains of :class:`PositionGains` in the numbers-only form."""
    return LawGains(gains.law, *gains[1:])


class FocGains(NamedTuple):
    """PI gains per axis and the limits of the current loop."""

    kp_d: float  # [V/A]
    ki_d: float  # [V/(A s)]
    kp_q: float  # [V/A]
    ki_q: float  # [V/(A s)]
    voltage_limit: float  # |v_dq| limit [V]; the inverter's Vdc/sqrt(3) applies as well
    d_inductance: float  # Ld for decoupling [H]
    q_inductance: float  # Lq for decoupling [H]
    magnet_flux: float  # lambda_m for back-EMF feed-forward [V s/rad]
    pole_pairs: int  # P


class MotorModel(NamedTuple):
    """What the current loop knows of the motor: its own parameters (foc_node's motor.*)."""

    stator_resistance: float  # Rs [ohm]
    d_inductance: float  # Ld [H]
    q_inductance: float  # Lq [H]
    torque_constant: float  # Kt [N m/A]
    pole_pairs: int  # P


def gains_from_bandwidth(bandwidth_hz: float, voltage_limit: float, motor: MotorModel) -> FocGains:
    """PI gains by pole-zero cancellation: Kp = L wc, Ki = Rs wc, wc = 2 pi bandwidth [Hz]."""
    wc = 2.0 * math.pi * bandwidth_hz
    return FocGains(
        motor.d_inductance * wc, motor.stator_resistance * wc,
        motor.q_inductance * wc, motor.stator_resistance * wc,
        voltage_limit, motor.d_inductance, motor.q_inductance, _magnet_flux(motor), motor.pole_pairs,
    )


def _magnet_flux(motor: MotorModel) -> float:
    """lambda_m of the motor model [V s/rad] (sc_model.motor.magnet_flux: a compiled kernel, loaded on first use)."""
    from sc_model.motor import magnet_flux

    return magnet_flux(motor)
