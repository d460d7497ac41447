"""The latency-aware law's predictor (controller.latency_compensation; beyond the paper, the idea of a Smith
predictor): the law acts on the state the crank will have when its command applies. Compiled kernels, no ROS.

At the sample t_k the command will apply at t_k + H, H the link's known latency (link.latency + link.jitter / 2)
times latency_compensation_scale. From the measured (theta, theta_dot) the nominal model (eqns 22-23, the law's own
sc_controller.laws.computed_torque.nominal_model) is integrated over [t_k, t_k + H] with RK4, steps of STEP_NS,
under the commands the controller has sent and believes in force then: each sent command from its own due
time t_j + H (it does not know which the link lost). The law then computes iq* from the predicted state.

``sent``: the commands sent and not yet superseded, a ring like sc_model.link's delay line: row 0 (first, count),
then (due [ns], iq* [A]) per command in the order sent.
"""

from __future__ import annotations

import math

import numpy as np
from sc_model.kernel import kernel

from sc_controller.laws.computed_torque import nominal_model

FULL = -1
STEP_NS = 1_000_000  # [ns] the prediction's RK4 step (the position loop's period, whatever a run's rate)


def sent_history(horizon: float, position_period: float = 1e-3) -> np.ndarray:
    """An empty history for a horizon of ``horizon`` [s] at samples ``position_period`` [s] apart."""
    return np.zeros((int(math.ceil(horizon / position_period)) + 6, 2))


@kernel
def _acceleration(theta: float, theta_dot: float, iq: float, nominal) -> float:
    m = nominal_model(theta, theta_dot, nominal)
    return m.f_n + m.g_n * iq + m.w_n  # eqn 23 with u = iq*


@kernel
def predicted_state(theta: float, theta_dot: float, now_ns: int, horizon_ns: int, sent, nominal,
                    step_ns: int) -> tuple[float, float]:
    """(theta [rad], theta_dot [rad/s]) at now + horizon, from the measured ones at ``now_ns`` under the commands of
    ``sent`` (RK4 steps of at most ``step_ns``; the command in force over a step: the newest due by its start)."""
    first, count = int(sent[0, 0]), int(sent[0, 1])
    rows = sent.shape[0] - 1
    iq, index = 0.0, 0
    while index < count and sent[1 + (first + index) % rows, 0] <= now_ns:
        iq = sent[1 + (first + index) % rows, 1]
        index += 1
    t, end = now_ns, now_ns + horizon_ns
    while t < end:
        while index < count and sent[1 + (first + index) % rows, 0] <= t:
            iq = sent[1 + (first + index) % rows, 1]
            index += 1
        h_ns = min(step_ns, end - t)
        if index < count:  # a command comes due within the step: the step ends there
            due = int(sent[1 + (first + index) % rows, 0])
            if t < due < t + h_ns:
                h_ns = due - t
        h = h_ns * 1e-9
        k1v = _acceleration(theta, theta_dot, iq, nominal)
        k2v = _acceleration(theta + 0.5 * h * theta_dot, theta_dot + 0.5 * h * k1v, iq, nominal)
        k3v = _acceleration(theta + 0.5 * h * (theta_dot + 0.5 * h * k1v), theta_dot + 0.5 * h * k2v, iq, nominal)
        k4v = _acceleration(theta + h * (theta_dot + 0.5 * h * k2v), theta_dot + h * k3v, iq, nominal)
        theta, theta_dot = (theta + h * theta_dot + h * h / 6.0 * (k1v + k2v + k3v),
                            theta_dot + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v))
        t += h_ns
    return theta, theta_dot


@kernel
def record_sent(sent, now_ns: int, due_ns: int, iq_ref: float) -> int:
    """The command ``iq_ref`` [A] sent now (``now_ns``), due at ``due_ns``, into the history; the commands superseded
    by now dropped (all due by now but the newest). 1, or FULL when there is no room (the caller grows it)."""
    first, count = int(sent[0, 0]), int(sent[0, 1])
    rows = sent.shape[0] - 1
    while count >= 2 and sent[1 + (first + 1) % rows, 0] <= now_ns:
        first, count = (first + 1) % rows, count - 1
    if count == rows:
        sent[0, 0], sent[0, 1] = first, count
        return FULL
    row = 1 + (first + count) % rows
    sent[row, 0], sent[row, 1] = due_ns, iq_ref
    sent[0, 0], sent[0, 1] = first, count + 1
    return 1

