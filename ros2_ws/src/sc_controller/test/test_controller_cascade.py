"""The cascade law's own terms: the feed-forward, the P-PI loops, the anti-windup (the switches to and from the paper's
laws: test_controller_computed_torque)."""

import math

import pytest
from sc_controller.laws.computed_torque import nominal_model
from sc_controller.laws.gains import PositionGains
from sc_controller.laws.position import position_step
from sc_model.kernel import pack
from sc_model.params import nominal
from sc_plant.config import load_plant_params

NOMINAL = nominal(load_plant_params())
PACKED = pack(NOMINAL)
CASCADE = PositionGains("cascade", 10.0, 0.5, 1.0, 1.0, 8.0, 0.1, 4.0, 1.2, 4.0, True)


def _desired(t: float) -> tuple[float, float, float]:
    """A smooth crank motion theta_d, its speed and acceleration [rad, rad/s, rad/s^2] (no stroke's end near)."""
    w = 2.0 * math.pi
    return 5.0 + 0.4 * math.sin(w * t), 0.4 * w * math.cos(w * t), -0.4 * w * w * math.sin(w * t)


def test_the_feedforward_alone_tracks_a_nominal_motion():
    """kp = kv = ki = 0: iq* = i_ff only. On the nominal model, started on the trajectory, the crank follows it (to
    the integration's error: RK4 at 0.1 ms, the command held over each step as a drive holds it)."""
    gains = CASCADE._replace(cascade_kp=0.0, cascade_kv=0.0, cascade_ki=0.0, current_limit=1e9)
    dt, memory = 1e-4, None
    theta, theta_dot, _ = _desired(0.0)

    def accel(th: float, th_dot: float, u: float) -> float:
        m = nominal_model(th, th_dot, PACKED)
        return m.f_n + m.g_n * u + m.w_n  # eqn 23

    worst = 0.0
    for k in range(10000):  # 1 s: a full cycle
        t = k * dt
        desired = _desired(t)
        worst = max(worst, abs(theta - desired[0]))
        out, memory = position_step(theta, theta_dot, t, desired[0], gains, PACKED, memory, desired[1], desired[2])
        u = out.iq_ref
        k1 = (theta_dot, accel(theta, theta_dot, u))
        k2 = (theta_dot + 0.5 * dt * k1[1], accel(theta + 0.5 * dt * k1[0], theta_dot + 0.5 * dt * k1[1], u))
        k3 = (theta_dot + 0.5 * dt * k2[1], accel(theta + 0.5 * dt * k2[0], theta_dot + 0.5 * dt * k2[1], u))
        k4 = (theta_dot + dt * k3[1], accel(theta + dt * k3[0], theta_dot + dt * k3[1], u))
        theta += dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        theta_dot += dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    # [rad]: open loop, only the hold of the command over each 0.1 ms drifts (0.23 mrad here); the motion is 0.4 rad
    assert worst < 1e-3
    idle, _ = position_step(5.0, 2.5, 0.0, 5.0, gains._replace(cascade_feedforward=False), PACKED, None, 2.5, 0.0)
    assert idle.iq_ref == 0.0


def test_the_first_sample_is_kv_times_the_speed_command_plus_the_feedforward():
    theta, theta_dot, desired = 4.712, 0.3, 5.760
    out, memory = position_step(theta, theta_dot, 0.0, desired, CASCADE, PACKED, None)
    speed_command = 0.0 + CASCADE.cascade_kp * (desired - theta)  # omega* = theta_dot_d + kp (theta_d - theta)
    m = nominal_model(desired, 0.0, PACKED)
    feedforward = (0.0 - m.f_n - m.w_n) / m.g_n
    assert out.iq_ref == pytest.approx(CASCADE.cascade_kv * (speed_command - theta_dot) + feedforward, abs=1e-12)
    assert memory.integral == 0.0 and memory.speed_error == pytest.approx(speed_command - theta_dot, abs=1e-12)


def test_the_integral_follows_ki_times_the_speed_error():
    gains = CASCADE._replace(current_limit=1e9)
    _, memory = position_step(5.0, 0.5, 0.0, 5.2, gains, PACKED, None)
    out, memory2 = position_step(5.001, 0.6, 0.001, 5.2, gains, PACKED, memory)
    assert memory2.integral == pytest.approx(0.001 * gains.cascade_ki * memory.speed_error, rel=1e-12)


def test_the_antiwindup_bounds_the_integral_under_saturation():
    """A far target and a huge ki: iq* at its limit every sample, the integral held (it never grows) and within the
    limit; released, the command comes off the limit at once (no wound-up integral to unwind)."""
    gains = CASCADE._replace(cascade_ki=1e4, current_limit=2.0)
    memory, integrals = None, []
    for k in range(200):
        out, memory = position_step(4.712, 0.0, k * 1e-3, 5.760, gains, PACKED, memory)
        assert out.iq_ref == 2.0 and out.iq_ref_unsaturated > 2.0
        integrals.append(memory.integral)
    assert set(integrals) == {0.0}  # saturated from the first sample: nothing integrated
    near, memory = position_step(5.7599, 0.0, 0.2, 5.760, gains, PACKED, memory)  # at the target now
    assert abs(near.iq_ref) < 0.1
    free = CASCADE._replace(cascade_ki=1e4, current_limit=1e9)  # without the limit the integral runs to 2e3 A...
    memory = None
    for k in range(200):
        _, memory = position_step(4.712, 0.0, k * 1e-3, 5.760, free, PACKED, memory)
    assert memory.integral > 1e3
    clamped = CASCADE._replace(cascade_ki=1e4, current_limit=2.0)
    out, memory = position_step(4.712, 0.0, 0.2, 5.760, clamped, PACKED, memory)  # ...and is clamped at once
    assert abs(memory.integral) <= 2.0


def test_a_step_of_zero_duration_is_a_step():
    """A motion whose speed and acceleration are zero is the step law to the bit, feed-forward included."""
    memory_a = memory_b = None
    for k, (theta, theta_dot) in enumerate([(4.712, 0.0), (4.8, 2.5), (5.0, 3.1), (5.5, 1.0)]):
        a, memory_a = position_step(theta, theta_dot, k * 1e-3, 5.760, CASCADE, PACKED, memory_a)
        b, memory_b = position_step(theta, theta_dot, k * 1e-3, 5.760, CASCADE, PACKED, memory_b, 0.0, 0.0)
        assert a == b and memory_a == memory_b
