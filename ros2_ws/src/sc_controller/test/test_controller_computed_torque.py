"""Robust and adaptive computed torque, and the switches between the three laws: the terms (the paper's claims on the
reference loop: sc_system; the cascade's own terms: test_controller_cascade)."""

import itertools
import math

import pytest
from sc_controller.laws.computed_torque import nominal_model
from sc_controller.laws.gains import MODES, PositionGains
from sc_controller.laws.position import GAP_HOLD, position_step
from sc_model.kernel import pack
from sc_model.mechanism import crank_dynamics
from sc_model.params import nominal
from sc_plant.config import load_plant_params

NOMINAL = nominal(load_plant_params())
PACKED = pack(NOMINAL)
GAINS = PositionGains("robust", 10.0, 0.5, 1.0, 1.0, 8.0, 0.1, 4.0, 1.2, 4.0, True)  # the cascade's as shipped


def test_initial_sliding_surface_and_command():
    out, _ = position_step(4.712, 0.0, 0.0, 5.760, GAINS, PACKED, None)
    assert out.sliding_surface == pytest.approx(-10.48, abs=1e-9)  # S(0) = lambda_e (4.712 - 5.760)
    # At rest the nominal friction term vanishes (tanh(0) = 0): u = -K S.
    assert out.iq_ref == pytest.approx(0.5 * 10.48, abs=1e-9)


def test_robust_law_cancels_the_nominal_model():
    # theta'' = f_n + G_n u + W_n with the robust u gives dS/dt = -G_n K S (eqns 38-41).
    theta, theta_dot = 5.0, 1.3
    out, _ = position_step(theta, theta_dot, 0.0, 5.76, GAINS._replace(current_limit=1e9), PACKED, None)
    m = nominal_model(theta, theta_dot, PACKED)
    theta_ddot = m.f_n + m.g_n * out.iq_ref + m.w_n
    s_dot = theta_ddot + GAINS.lambda_e * theta_dot  # S = theta_dot + lambda_e e, theta_d constant
    assert s_dot == pytest.approx(-m.g_n * GAINS.k_gain * out.sliding_surface, rel=1e-9)


def test_nominal_model_is_the_plant_physics():
    dyn = crank_dynamics(5.0, 1.3, NOMINAL)
    m = nominal_model(5.0, 1.3, PACKED)
    assert (m.f_n, m.g_n, m.w_n) == (dyn.f, dyn.g * NOMINAL.torque_constant, dyn.w)


def test_adaptive_estimates_follow_eqns_48_49():
    gains = GAINS._replace(mode="adaptive", eta_beta=2.0, eta_gamma=3.0)
    out0, mem = position_step(4.8, 0.5, 0.0, 5.76, gains, PACKED, None)
    out1, _ = position_step(4.81, 0.6, 0.001, 5.76, gains, PACKED, mem)
    f_n0 = nominal_model(4.8, 0.5, PACKED).f_n
    assert out1.beta_hat == pytest.approx(out0.beta_hat - 0.001 * 2.0 * out0.sliding_surface * f_n0, rel=1e-12)
    assert out1.gamma_hat == pytest.approx(out0.gamma_hat - 0.001 * 3.0 * out0.sliding_surface, rel=1e-12)


def test_command_is_saturated_at_the_current_limit():
    out, _ = position_step(4.712, 0.0, 0.0, 5.760, GAINS._replace(current_limit=2.0), PACKED, None)
    assert out.iq_ref_unsaturated == pytest.approx(5.24, abs=1e-9)
    assert out.iq_ref == 2.0


def test_robust_law_with_a_trajectory_cancels_the_nominal_model():
    # e = theta - theta_d, S = de/dt + lambda_e e, theta_ddot_ref = theta_ddot_d - lambda_e de/dt (eqns 29-31):
    # on the nominal model the robust law gives dS/dt = -G_n K S while tracking too.
    theta, theta_dot, desired, desired_speed, desired_acceleration = 5.0, 1.3, 5.2, 0.9, -3.0
    gains = GAINS._replace(current_limit=1e9)
    out, _ = position_step(theta, theta_dot, 0.0, desired, gains, PACKED, None, desired_speed,
                                  desired_acceleration)
    assert out.sliding_surface == pytest.approx((theta_dot - desired_speed) + gains.lambda_e * (theta - desired))
    m = nominal_model(theta, theta_dot, PACKED)
    theta_ddot = m.f_n + m.g_n * out.iq_ref + m.w_n
    s_dot = (theta_ddot - desired_acceleration) + gains.lambda_e * (theta_dot - desired_speed)
    assert s_dot == pytest.approx(-m.g_n * gains.k_gain * out.sliding_surface, rel=1e-9)


@pytest.mark.parametrize("mode", MODES)
def test_a_step_with_zero_desired_speed_and_acceleration_is_the_step_law_to_the_bit(mode):
    gains = GAINS._replace(mode=mode)
    memory_a = memory_b = None
    for k, (theta, theta_dot) in enumerate([(4.712, 0.0), (4.72, -0.0), (4.8, 2.5), (5.0, 3.1)]):
        a, memory_a = position_step(theta, theta_dot, k * 1e-3, 5.760, gains, PACKED, memory_a)
        b, memory_b = position_step(theta, theta_dot, k * 1e-3, 5.760, gains, PACKED, memory_b, 0.0, 0.0)
        assert a == b and memory_a == memory_b
        assert [math.copysign(1.0, x) for x in a] == [math.copysign(1.0, y) for y in b]  # -0.0 stays -0.0


ADAPTIVE = GAINS._replace(mode="adaptive")
SAMPLES = [(4.712 + 0.01 * k, 1.0 + 0.1 * k) for k in range(20)]  # a motion, one sample per ms


def _run(gains, samples=SAMPLES, applying=lambda k: True, memory=None, start=0):
    outs = []
    for k, (theta, theta_dot) in enumerate(samples, start):
        out, memory = position_step(theta, theta_dot, k * 1e-3, 5.760, gains, PACKED, memory,
                                           drive_applying=applying(k))
        outs.append(out)
    return outs, memory


def test_the_estimates_hold_while_the_command_saturates():
    free, _ = _run(ADAPTIVE._replace(current_limit=1e9))
    held, _ = _run(ADAPTIVE._replace(current_limit=0.2))  # |u| > 0.2 A at every sample: never applied in full
    assert all(o.iq_ref_unsaturated > 0.2 for o in held) and all(o.iq_ref == 0.2 for o in held)
    assert len({(o.beta_hat, o.gamma_hat) for o in held}) == 1  # the first sample's (nominal) values, held
    assert len({(o.beta_hat, o.gamma_hat) for o in free}) == len(free)  # unsaturated: they move every sample


def test_the_estimates_hold_while_the_drive_does_not_apply_the_command():
    outs, _ = _run(ADAPTIVE._replace(current_limit=1e9), applying=lambda k: not 5 <= k < 12)
    moving = [(a.beta_hat, a.gamma_hat) != (b.beta_hat, b.gamma_hat) for a, b in zip(outs, outs[1:], strict=False)]
    # Sample k integrates the interval after sample k - 1: held for k - 1 in 5..11, i.e. k in 6..12.
    assert [k + 1 for k, m in enumerate(moving) if not m] == list(range(6, 13))


def _memory_moves(gains, times):
    """Over each interval between ``times`` (a motion as SAMPLES', longer): whether the adaptive estimates (adaptive)
    or the cascade's integral (cascade) moved (the k-th: over the interval that ends at sample k + 1)."""
    memory, kept = None, []
    for k, t in enumerate(times):
        _, memory = position_step(4.712 + 0.01 * k, 1.0 + 0.1 * k, t, 5.760, gains, PACKED, memory)
        kept.append((memory.beta_hat, memory.gamma_hat) if gains.mode == "adaptive" else memory.integral)
    return [a != b for a, b in zip(kept, kept[1:], strict=False)]


@pytest.mark.parametrize("mode", ["adaptive", "cascade"])
def test_the_estimates_and_the_integral_hold_over_a_gap_in_the_samples_and_the_hold_after_it(mode):
    """A controller stopped for 0.5 s (real time): no wind-up over the gap (more than GAP of the run's shortest
    intervals), nor over the GAP_HOLD intervals after it (while the drive's news, a latched fault, comes); then they
    move again. Evenly spaced samples (as lock-step's) are never a gap, whatever their rate."""
    gains = GAINS._replace(mode=mode, current_limit=1e9)
    after = [0.509 + k * 1e-3 for k in range(GAP_HOLD + 10)]
    paused = _memory_moves(gains, [k * 1e-3 for k in range(10)] + after)
    assert [k + 1 for k, moved in enumerate(paused) if not moved] == list(range(10, 11 + GAP_HOLD))
    # Resumed, the controller may first take a sample stamped within the pause (the last its transport kept), then
    # the newest: two long intervals in a row, both gaps; the hold counts from the second.
    paused = _memory_moves(gains, [k * 1e-3 for k in range(10)] + [0.266] + after)
    assert [k + 1 for k, moved in enumerate(paused) if not moved] == list(range(10, 12 + GAP_HOLD))
    for period in (1e-3, 0.1, 1.0):  # a position loop at 1 kHz, 10 Hz, 1 Hz
        assert all(_memory_moves(gains, [k * period for k in range(30)])), period


@pytest.mark.parametrize(("before", "after"), list(itertools.permutations(MODES, 2)))
def test_a_change_of_mode_gives_no_step_and_fades_into_the_new_law(before, after):
    gains = GAINS._replace(mode=before, current_limit=1e9, mode_switch_fade=0.005)
    first, memory = _run(gains, SAMPLES[:10])
    switched, _ = _run(gains._replace(mode=after), SAMPLES[10:], memory=memory, start=10)
    continued, _ = _run(gains, SAMPLES[10:], memory=memory, start=10)  # what the old law would have said
    fresh, _ = _run(gains._replace(mode=after), SAMPLES[10:], start=10)  # the new law with no history
    assert switched[0].iq_ref == pytest.approx(continued[0].iq_ref, abs=1e-12)  # bumpless at the switch
    step = max(abs(b.iq_ref - a.iq_ref) for a, b in zip(first, first[1:], strict=False))
    assert all(abs(b.iq_ref - a.iq_ref) <= 2 * step for a, b in zip(switched, switched[1:], strict=False))
    if (before, after) != ("robust", "adaptive"):  # (adaptive starts from robust's beta, gamma: no step there)
        assert abs(continued[0].iq_ref - fresh[0].iq_ref) > 1e-3  # (there was a step to avoid)
    if after == "robust":  # 5 ms later the fade is over: the robust law itself
        assert switched[6].iq_ref == fresh[6].iq_ref
    if after == "cascade":  # its integral took the difference (within the limit): nothing fades
        assert switched[0].iq_ref_unsaturated == pytest.approx(continued[0].iq_ref_unsaturated, abs=1e-12)
        assert all(o.iq_ref_unsaturated == o.iq_ref for o in switched)
