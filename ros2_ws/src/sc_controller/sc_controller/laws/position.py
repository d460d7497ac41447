"""The position law of one sample: the law in force (robust, adaptive or cascade), its memory, and the switches
between them without a step in iq*.

    robust    u = alpha theta_ddot_ref + beta f_n + gamma - K S          (eqn 38; sc_controller.laws.computed_torque)
    adaptive  u = alpha theta_ddot_ref + beta_hat f_n + gamma_hat - K S  (eqns 42, 48-49)
    cascade   u = kv (omega* - theta_dot) + I + i_ff                     (sc_controller.laws.cascade)
    iq* = u limited to +-current_limit

Memory advances on the sample stamps (forward Euler over the last interval, with the previous sample's values), so
the law needs no rate parameter. Two things the paper leaves out, neither active in its (unsaturated, single-mode)
runs:
  anti-windup   the adaptive estimates and the cascade's integral hold over an interval whose command was
                saturated (|u| > current_limit) or that the drive did not apply (``drive_applying`` false), and
                over a gap in the samples (an interval more than GAP times the shortest of the run: the
                controller stopped, or its samples did) and over the GAP_HOLD intervals after it
  bumpless      at a change of law, what the old law and the new one differ by at that sample is added to the new
                one and fades out linearly over ``mode_switch_fade`` [s]; entering the cascade, its integral takes
                that difference instead (within +-current_limit), so iq* is continuous and nothing fades
One source for every caller, compiled (:data:`position_kernel`): position_controller_node runs it with its memory in
a record (:func:`position_law_in_place`), the closed loop's composition (sc_system.loop) as it is; :func:`position_step`
runs it interpreted, for the tests and the tools.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from sc_model.kernel import kernel

from sc_controller.laws.cascade import advanced_integral, cascade_command, cascade_feedforward, speed_error
from sc_controller.laws.computed_torque import adapted_estimates, computed_torque_command, nominal_model
from sc_controller.laws.gains import ADAPTIVE, CASCADE, PositionGains

# An interval more than GAP times the shortest of the run (the position loop's period, as the law learns it from its
# stamps) is a gap in the samples: over 10 ms at the shipped 1 kHz; lock-step's samples are evenly spaced and never
# make one, at any rate. What the drive applied over a gap is not known, nor, for a while after it, whether it applies
# now: in real time a drive whose commands stopped for its command watchdog's 50 ms has latched its fault, and the
# news of it (/diagnostics, sent during the gap) reaches the controller 1-3 samples after it resumed, or once the
# writer's next heartbeat (50 ms, sc_runtime's Fast DDS profile) has repaired what the transport lost (51 ms seen).
# So the estimates and the integral hold over the gap and over the GAP_HOLD intervals after it (100 ms at 1 kHz), and
# from then on as the drive's faults say: no wind-up across a pause of the controller. (The first samples it answers
# after a pause may be stamped within it, the last its transport kept: each is a gap of its own, or within the hold.)
GAP = 10
GAP_HOLD = 100


class PositionMemory(NamedTuple):
    """What the law carries between samples."""

    law: int  # the previous sample's law (sc_controller.laws.gains: ROBUST, ADAPTIVE, CASCADE)
    beta_hat: float  # [A s^2/rad]
    gamma_hat: float  # [A]
    sliding_surface: float  # S at the previous sample [rad/s]
    f_n: float  # f_n at the previous sample [rad/s^2]
    time: float  # previous sample time [s]
    integrate: bool = True  # the previous sample's command was applied unsaturated, after a gap's hold: they advance
    switch_offset: float = 0.0  # old law's u - new law's u at the last change of law [A]
    switch_time: float = 0.0  # when that change happened [s]
    speed_error: float = 0.0  # the cascade's omega* - theta_dot at the previous sample [rad/s]
    integral: float = 0.0  # the cascade's integral I [A]
    period: float = 0.0  # the shortest interval between two samples of the run so far [s] (0: none yet)
    hold: int = 0  # intervals still to hold after a gap in the samples (GAP_HOLD)


class ControlOutput(NamedTuple):
    """The command and the signals of eqns 29-42 at one sample."""

    error: float  # e [rad]
    error_rate: float  # de/dt [rad/s]
    sliding_surface: float  # S [rad/s]
    beta_hat: float  # beta or beta_hat [A s^2/rad]
    gamma_hat: float  # gamma or gamma_hat [A]
    iq_ref_unsaturated: float  # u [A]
    iq_ref: float  # u limited to +-current_limit [A]


NO_MEMORY = PositionMemory(0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0)  # before the first sample


def position_step(
    theta: float,
    theta_dot: float,
    time: float,
    target_crank_angle: float,
    gains: PositionGains,
    nominal: np.ndarray,
    memory: PositionMemory | None,
    target_crank_speed: float = 0.0,
    target_crank_acceleration: float = 0.0,
    drive_applying: bool = True,
) -> tuple[ControlOutput, PositionMemory]:
    """One position-loop sample: crank angle [rad] and speed [rad/s] at ``time`` [s] -> iq* [A].

    The desired trajectory at ``time``: theta_d = ``target_crank_angle`` [rad], theta_dot_d [rad/s] and
    theta_ddot_d [rad/s^2] (sc_model.trajectory; both 0 for a step, which is then the step law to the bit).
    ``drive_applying``: false while the drive is known not to apply the command. ``nominal``: the nominal
    model's parameters, packed (sc_model.plant.pack). ``memory`` is None at the first sample: the adaptive
    estimates then start from the nominal beta and gamma at the present state, the cascade's integral from 0.
    """
    started = memory is not None
    return position_law(theta, theta_dot, time, target_crank_angle, target_crank_speed, target_crank_acceleration,
                        gains, nominal, memory if started else NO_MEMORY, started, drive_applying)


def position_law(theta: float, theta_dot: float, time: float, target_crank_angle: float, target_crank_speed: float,
                 target_crank_acceleration: float, gains, nominal: np.ndarray, memory: PositionMemory, started: bool,
                 drive_applying: bool) -> tuple[ControlOutput, PositionMemory]:
    """The law of :func:`position_step`, in the subset numba compiles (``started`` false: no memory yet).
    ``gains``: anything with the fields of sc_controller.laws.gains.LawGains (a PositionGains, or a record)."""
    law = gains.law
    error = theta - target_crank_angle
    error_rate = theta_dot - target_crank_speed
    sliding_surface = error_rate + gains.lambda_e * error  # eqn 30
    theta_ddot_ref = -gains.lambda_e * error_rate  # eqn 31 (as a step's to the bit: no + 0.0 that turns -0.0 to 0.0)
    if target_crank_acceleration:
        theta_ddot_ref = target_crank_acceleration - gains.lambda_e * error_rate
    model = nominal_model(theta, theta_dot, nominal)
    alpha = 1.0 / model.g_n
    beta, gamma = -alpha, -alpha * model.w_n  # eqns 35-37
    beta_hat, gamma_hat = beta, gamma
    omega_error = speed_error(theta_dot, error, target_crank_speed, gains.cascade_kp)
    feedforward = 0.0
    if gains.cascade_feedforward and (law == CASCADE or memory.law == CASCADE):
        feedforward = cascade_feedforward(target_crank_angle, target_crank_speed, target_crank_acceleration, nominal)
    integral = 0.0
    switch_offset, switch_time = 0.0, time
    period = 0.0
    hold = 0
    if started:
        switch_offset, switch_time = memory.switch_offset, memory.switch_time
        dt = time - memory.time
        period = dt if memory.period == 0.0 else min(memory.period, dt)
        gap = memory.period > 0.0 and dt > GAP * memory.period  # this sample ends a gap in the samples
        hold = GAP_HOLD if gap else max(memory.hold - 1, 0)
        advance = memory.integrate and not gap
        old_beta, old_gamma = beta, gamma  # the estimates the previous sample's law has now
        old_integral = 0.0
        if memory.law == ADAPTIVE:
            old_beta, old_gamma = memory.beta_hat, memory.gamma_hat  # held (anti-windup) unless:
            if advance:  # eqns 48-49
                old_beta, old_gamma = adapted_estimates(memory.beta_hat, memory.gamma_hat, memory.sliding_surface,
                                                        memory.f_n, dt, alpha, gains.eta_beta, gains.eta_gamma)
            if law == ADAPTIVE:
                beta_hat, gamma_hat = old_beta, old_gamma
        elif memory.law == CASCADE:
            old_integral = memory.integral  # held (anti-windup) unless:
            if advance:
                old_integral = advanced_integral(memory.integral, memory.speed_error, dt, gains.cascade_ki,
                                                 gains.current_limit)
            integral = old_integral
        if memory.law != law:
            fading = switch_offset * _fade(time - switch_time, gains.mode_switch_fade)
            if memory.law != CASCADE and law != CASCADE:  # between the paper's laws: the terms they differ in
                switch_offset = (old_beta - beta_hat) * model.f_n + (old_gamma - gamma_hat) + fading
            else:
                old_u = fading + (cascade_command(omega_error, old_integral, feedforward, gains.cascade_kv)
                                  if memory.law == CASCADE else
                                  computed_torque_command(alpha, theta_ddot_ref, old_beta, old_gamma, model.f_n,
                                                          gains.k_gain, sliding_surface))
                if law == CASCADE:  # the integral takes the difference: iq* continuous, nothing to fade
                    integral = min(gains.current_limit, max(-gains.current_limit,
                                   old_u - cascade_command(omega_error, 0.0, feedforward, gains.cascade_kv)))
                    switch_offset = 0.0
                else:
                    switch_offset = old_u - computed_torque_command(alpha, theta_ddot_ref, beta_hat, gamma_hat,
                                                                    model.f_n, gains.k_gain, sliding_surface)
            switch_time = time
    if law == CASCADE:
        u = cascade_command(omega_error, integral, feedforward, gains.cascade_kv)
    else:
        u = computed_torque_command(alpha, theta_ddot_ref, beta_hat, gamma_hat, model.f_n, gains.k_gain,
                                    sliding_surface)
    if switch_offset:
        u += switch_offset * _fade(time - switch_time, gains.mode_switch_fade)
    iq_ref = min(gains.current_limit, max(-gains.current_limit, u))
    integrate = drive_applying and abs(u) <= gains.current_limit and hold == 0
    return (
        ControlOutput(error, error_rate, sliding_surface, beta_hat, gamma_hat, u, iq_ref),
        PositionMemory(law, beta_hat, gamma_hat, sliding_surface, model.f_n, time, integrate, switch_offset,
                       switch_time, omega_error, integral, period, hold),
    )


@kernel
def _fade(elapsed: float, duration: float) -> float:
    """1 at a change of law, falling linearly to 0 after ``duration`` [s] (0: at once)."""
    return 0.0 if elapsed >= duration else 1.0 - elapsed / duration


position_kernel = kernel(position_law)  # the same source compiled, for compiled callers


@kernel
def position_law_in_place(theta: float, theta_dot: float, time: float, target_crank_angle: float,
                          target_crank_speed: float, target_crank_acceleration: float, gains: np.ndarray,
                          nominal: np.ndarray, memory: np.ndarray, started: bool, drive_applying: bool,
                          output: np.ndarray) -> None:
    """:func:`position_law` as position_controller_node runs it, compiled: ``gains`` a packed LawGains, ``memory`` a
    packed :class:`PositionMemory` record (advanced in place; ``started`` false at the first sample) and the sample's
    :class:`ControlOutput` written into ``output`` (7 floats). One compiled call of numbers and arrays costs ~1 us
    here; the interpreted law's calls of its compiled terms cost several."""
    r = memory[0]
    out, new = position_kernel(theta, theta_dot, time, target_crank_angle, target_crank_speed,
                               target_crank_acceleration, gains[0], nominal,
                               PositionMemory(r.law, r.beta_hat, r.gamma_hat, r.sliding_surface, r.f_n, r.time,
                                              r.integrate, r.switch_offset, r.switch_time, r.speed_error, r.integral,
                                              r.period, r.hold),
                               started, drive_applying)
    r.law, r.beta_hat, r.gamma_hat, r.sliding_surface, r.f_n, r.time = (new.law, new.beta_hat, new.gamma_hat,
                                                                        new.sliding_surface, new.f_n, new.time)
    r.integrate, r.switch_offset, r.switch_time, r.speed_error = (new.integrate, new.switch_offset, new.switch_time,
                                                                  new.speed_error)
    r.integral, r.period, r.hold = new.integral, new.period, new.hold
    output[0], output[1], output[2], output[3] = out.error, out.error_rate, out.sliding_surface, out.beta_hat
    output[4], output[5], output[6] = out.gamma_hat, out.iq_ref_unsaturated, out.iq_ref
