"""The delay margin of a law at the step's target: predicted from the linearised closed loop, measured on the batch
engine by bisection on ``link.latency`` (docs/model.md, "The delay margin"). Pure numpy, no ROS.

Linearised at rest at the target theta* (e = theta - theta*, the dry friction left out: at rest it is a
stiction no linear model holds), the plant is  e'' = a1 e' + a0 e + G u(t - tau)  with a1 = df/d theta_dot,
a0 = df/d theta and G of sc_model.mechanism.crank_dynamics at theta* (the plant's own parameters: the load case's
mass), and each law a linear controller u = -C(s) e of its nominal model's (a1n, a0n, Gn):

    robust    C(s) = ((lambda_e + a1n)/Gn + K) s + a0n/Gn + K lambda_e   (eqn 38: alpha(theta''_ref - f_n) - K S)
    adaptive  C(s) = robust + eta_gamma (s + lambda_e)/s                 (eqn 49: gamma_hat integrates -S;
                                                                         beta_hat's term vanishes with f_n)
    cascade   C(s) = (s + kp)(kv + ki/s) - a1n/Gn s - a0n/Gn             (the P-PI; i_ff's speed terms)

The loop L(s) = C(s) P(s) H(s) e^(-s tau) with P = G/(s^2 - a1 s - a0) and H the loop's own lags: the position
sample's hold (half a sample, e^(-s Tp/2)) and the current loop (first order at current_bandwidth). The phase margin
PM at the gain crossover wc gives the latency the link may add: tau = PM / wc.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

DIFF = 1e-6  # the finite differences' step [rad, rad/s]


class Margin(NamedTuple):
    """A law's predicted delay margin at the target."""

    delay_margin: float  # [s] the latency the link may add before the loop loses stability
    crossover: float  # [rad/s] the gain crossover of L(jw)
    phase_margin: float  # [rad]


def linearised(theta: float, params) -> tuple[float, float, float]:
    """(a1 [1/s], a0 [1/s^2], G [rad/(s^2 A)]) of theta'' = f + G u at rest at ``theta`` [rad], without the dry
    friction (sc_model.params.PlantParams ``params``)."""
    from sc_model.mechanism import crank_dynamics

    p = params._replace(friction_coefficient=0.0, external_force=0.0)
    f0 = crank_dynamics(theta, 0.0, p).f
    a1 = (crank_dynamics(theta, DIFF, p).f - f0) / DIFF
    a0 = (crank_dynamics(theta + DIFF, 0.0, p).f - f0) / DIFF
    return a1, a0, crank_dynamics(theta, 0.0, p).g * p.torque_constant


def controller(setup, theta: float) -> Callable[[np.ndarray], np.ndarray]:
    """C(s) of ``setup``'s law (sc_system.reference_loop.Setup) linearised at ``theta`` [rad], as a function of s."""
    a1n, a0n, gn = linearised(theta, setup.nominal)
    g = setup.gains
    if g.mode == "cascade":
        return lambda s: (s + g.cascade_kp) * (g.cascade_kv + g.cascade_ki / s) - (a1n * s + a0n) / gn
    robust = lambda s: ((g.lambda_e + a1n) / gn + g.k_gain) * s + a0n / gn + g.k_gain * g.lambda_e  # noqa: E731
    if g.mode == "adaptive":
        return lambda s: robust(s) + g.eta_gamma * (s + g.lambda_e) / s
    return robust


def predicted_margin(setup, theta: float | None = None) -> Margin:
    """The delay margin of ``setup``'s law at its step's target (theta: the target's crank angle, by default
    ``setup.target_position``'s on the branch of ``setup.branch_angle``)."""
    from sc_model.inverse_kinematics import crank_angle_for_slider

    if theta is None:
        theta = crank_angle_for_slider(setup.target_position, setup.nominal, setup.branch_angle)
    a1, a0, g = linearised(theta, setup.plant)
    c = controller(setup, theta)
    sample = setup.schedule.position_divider / setup.schedule.current_loop_rate  # [s]
    bandwidth = setup.foc.kp_q / setup.foc.q_inductance  # [rad/s] the PI's pole-zero cancellation: kp = wb Lq

    def loop(s):
        return c(s) * g / (s * s - a1 * s - a0) * np.exp(-s * sample / 2) / (1 + s / bandwidth)

    w = np.logspace(-1, 4, 20001)
    magnitude = np.abs(loop(1j * w))
    above = np.nonzero(magnitude >= 1.0)[0]
    if not len(above) or above[-1] == len(w) - 1:
        return Margin(math.nan, math.nan, math.nan)
    i = above[-1]  # the last crossing from above: the gain crossover
    wc = float(np.interp(0.0, [math.log(magnitude[i + 1]), math.log(magnitude[i])], [w[i + 1], w[i]]))
    pm = (float(np.angle(loop(1j * wc))) + math.pi) % (2 * math.pi)
    return Margin(pm / wc, wc, pm)


def measured_margins(setups: Sequence, duration: float = 5.0, low: float = 1e-3, high: float = 0.4,
                     grid: int = 24, halvings: int = 7) -> list[float]:
    """Each setup's measured delay margin [s]: the smallest ``link.latency`` at which its step loses stability
    (sc_model.metrics.unstable over ``duration`` [s]), by a log grid over [low, high] and ``halvings`` bisections
    between the last stable latency and the first unstable one, every step of the search one batch of all setups;
    inf where none in the grid is unstable, 0 where the lowest is."""
    from sc_model.metrics import unstable

    from sc_study.batch import simulate, times
    from sc_study.study import COLUMN

    def lost(latencies: Sequence[float], which: Sequence[int]) -> list[bool]:
        batch = [setups[i]._replace(link=setups[i].link._replace(latency=float(lat))) for i, lat in
                 zip(which, latencies, strict=True)]
        traces = simulate(batch, duration)
        t = times(batch[0].schedule, duration)
        return [unstable(t, trace[:, COLUMN["error"]], not np.all(np.isfinite(trace))) for trace in traces]

    latencies = np.geomspace(low, high, grid)
    n = len(setups)
    flags = lost([lat for _ in range(n) for lat in latencies], [i for i in range(n) for _ in latencies])
    bounds = []
    for i in range(n):
        row = flags[i * grid:(i + 1) * grid]
        first = next((j for j, flag in enumerate(row) if flag), None)
        bounds.append(None if first is None else (0.0 if first == 0 else latencies[first - 1], latencies[first]))
    searching = [i for i, b in enumerate(bounds) if b is not None and b[0] > 0.0]
    for _ in range(halvings):
        if not searching:
            break
        middles = [math.sqrt(bounds[i][0] * bounds[i][1]) for i in searching]
        for i, middle, flag in zip(searching, middles, lost(middles, searching), strict=True):
            bounds[i] = (bounds[i][0], middle) if flag else (middle, bounds[i][1])
    return [math.inf if b is None else b[1] for b in bounds]
