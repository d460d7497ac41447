"""Robust and adaptive computed-torque position control of the crank (paper sections 3 and 4).

    e = theta - theta_d,  S = de/dt + lambda_e e                      (eqns 29-30)
    theta_ddot_ref = theta_ddot_d - lambda_e de/dt                   (eqn 31; a step: theta_dot_d = theta_ddot_d = 0)
    nominal model theta'' = f_n + G_n u + W_n, u = iq*               (eqns 22-23)
    alpha = 1/G_n, beta = -1/G_n, gamma = -W_n/G_n                    (eqns 35-37)
    robust:   u = alpha theta_ddot_ref + beta f_n + gamma - K S       (eqn 38)
    adaptive: u = alpha theta_ddot_ref + beta_hat f_n + gamma_hat - K S         (eqn 42)
              d beta_hat/dt = -eta_beta sgn(alpha) S f_n,  d gamma_hat/dt = -eta_gamma sgn(alpha) S
                                                                      (eqns 48-49)
The nominal model is the plant's own :func:`crank_dynamics` with the nominal parameters (compiled).
The estimates advance on the sample stamps (forward Euler over the last interval, using the
previous sample's S and f_n), so the law needs no rate parameter.

Two things the paper leaves out, neither active in its (unsaturated, single-mode) runs:
  anti-windup   the estimates hold over an interval whose command was saturated (|u| > current_limit)
                or that the drive did not apply (``drive_applying`` false: a tripped power stage)
  bumpless      at a change of mode, what the old law and the new one differ by at that sample is
                added to the new one and fades out linearly over ``mode_switch_fade`` [s]: no step in iq*
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sc_model.kernel import kernel
from sc_model.mechanism import crank_dynamics

from sc_controller.laws.gains import ComputedTorqueGains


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


class ControllerMemory(NamedTuple):
    """What the law carries between samples (the adaptive estimates and the last sample)."""

    adaptive: bool  # the previous sample's law was the adaptive one
    beta_hat: float  # [A s^2/rad]
    gamma_hat: float  # [A]
    sliding_surface: float  # S at the previous sample [rad/s]
    f_n: float  # f_n at the previous sample [rad/s^2]
    time: float  # previous sample time [s]
    integrate: bool = True  # the previous sample's command was applied unsaturated: the estimates advance
    switch_offset: float = 0.0  # old law's u - new law's u at the last change of mode [A]
    switch_time: float = 0.0  # when that change happened [s]


class ControlOutput(NamedTuple):
    """The command and the signals of eqns 29-42 at one sample."""

    error: float  # e [rad]
    error_rate: float  # de/dt [rad/s]
    sliding_surface: float  # S [rad/s]
    beta_hat: float  # beta or beta_hat [A s^2/rad]
    gamma_hat: float  # gamma or gamma_hat [A]
    iq_ref_unsaturated: float  # u [A]
    iq_ref: float  # u limited to +-current_limit [A]


def computed_torque_step(
    theta: float,
    theta_dot: float,
    time: float,
    target_crank_angle: float,
    gains: ComputedTorqueGains,
    nominal: np.ndarray,
    memory: ControllerMemory | None,
    target_crank_speed: float = 0.0,
    target_crank_acceleration: float = 0.0,
    drive_applying: bool = True,
) -> tuple[ControlOutput, ControllerMemory]:
    """One position-loop sample: crank angle [rad] and speed [rad/s] at ``time`` [s] -> iq* [A].

    The desired trajectory at ``time``: theta_d = ``target_crank_angle`` [rad], theta_dot_d
    [rad/s] and theta_ddot_d [rad/s^2] (sc_model.trajectory; both 0 for a step, which is then the
    step law to the bit). ``drive_applying``: false while the drive is known not to apply the command.

    ``nominal``: the nominal model's parameters, packed (sc_model.plant.pack). ``memory`` is None at the
    first sample: the adaptive estimates then start from the nominal beta and gamma at the present
    state, as they do when the mode changes to adaptive. The nodes run :func:`computed_torque_law`
    interpreted (its few lines of arithmetic cost less than passing the gains and memory to compiled code);
    the batch engine runs the same source compiled (:data:`computed_torque_kernel`).
    """
    started = memory is not None
    return computed_torque_law(theta, theta_dot, time, target_crank_angle, target_crank_speed,
                               target_crank_acceleration, gains, nominal, memory if started else NO_MEMORY, started,
                               drive_applying)


NO_MEMORY = ControllerMemory(False, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0)  # before the first sample


def computed_torque_law(theta: float, theta_dot: float, time: float, target_crank_angle: float,
                        target_crank_speed: float, target_crank_acceleration: float, gains, nominal: np.ndarray,
                        memory: ControllerMemory, started: bool,
                        drive_applying: bool) -> tuple[ControlOutput, ControllerMemory]:
    """The law of :func:`computed_torque_step`, in the subset numba compiles (``started`` false: no memory
    yet). ``gains``: anything with the fields of :class:`LawGains` (a ComputedTorqueGains, or a record)."""
    error = theta - target_crank_angle
    error_rate = theta_dot - target_crank_speed
    sliding_surface = error_rate + gains.lambda_e * error  # eqn 30
    theta_ddot_ref = -gains.lambda_e * error_rate  # eqn 31 (as a step's to the bit: no + 0.0 that turns -0.0 to 0.0)
    if target_crank_acceleration:
        theta_ddot_ref = target_crank_acceleration - gains.lambda_e * error_rate
    model = nominal_model(theta, theta_dot, nominal)
    alpha = 1.0 / model.g_n
    beta, gamma = -alpha, -alpha * model.w_n
    beta_hat, gamma_hat = beta, gamma
    switch_offset, switch_time = 0.0, time
    if started:
        switch_offset, switch_time = memory.switch_offset, memory.switch_time
        old_beta, old_gamma = beta, gamma  # the estimates the previous sample's law has now
        if memory.adaptive:
            old_beta, old_gamma = memory.beta_hat, memory.gamma_hat  # held (anti-windup) unless:
            if memory.integrate:  # eqns 48-49
                dt = time - memory.time
                sign_alpha = math.copysign(1.0, alpha)
                old_beta = memory.beta_hat - dt * gains.eta_beta * sign_alpha * memory.sliding_surface * memory.f_n
                old_gamma = memory.gamma_hat - dt * gains.eta_gamma * sign_alpha * memory.sliding_surface
            if gains.adaptive:
                beta_hat, gamma_hat = old_beta, old_gamma
        if memory.adaptive != gains.adaptive:  # bumpless: the old law's u minus the new one's, to fade out from now
            switch_offset = ((old_beta - beta_hat) * model.f_n + (old_gamma - gamma_hat)
                             + switch_offset * _fade(time - switch_time, gains.mode_switch_fade))
            switch_time = time
    u = alpha * theta_ddot_ref + beta_hat * model.f_n + gamma_hat - gains.k_gain * sliding_surface
    if switch_offset:
        u += switch_offset * _fade(time - switch_time, gains.mode_switch_fade)
    iq_ref = min(gains.current_limit, max(-gains.current_limit, u))
    integrate = drive_applying and abs(u) <= gains.current_limit
    return (
        ControlOutput(error, error_rate, sliding_surface, beta_hat, gamma_hat, u, iq_ref),
        ControllerMemory(bool(gains.adaptive), beta_hat, gamma_hat, sliding_surface, model.f_n, time, integrate,
                         switch_offset, switch_time),
    )


@kernel
def _fade(elapsed: float, duration: float) -> float:
    """1 at a change of mode, falling linearly to 0 after ``duration`` [s] (0: at once)."""
    return 0.0 if elapsed >= duration else 1.0 - elapsed / duration


computed_torque_kernel = kernel(computed_torque_law)  # the same source compiled, for compiled callers
