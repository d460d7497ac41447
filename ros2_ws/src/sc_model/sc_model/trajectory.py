"""Slider motions and the crank trajectories they ask for: pure functions, no ROS.

A motion is a desired slider position X_d(t) with continuous acceleration:

    point to point  X_d = X0 + (X1 - X0) s(t / T),  s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5  (minimum jerk:
                    zero speed and acceleration at both ends)
    reciprocation   strokes of that shape, X0 -> X_far -> X0 in one period P, for a number of cycles

and it is mapped to the crank through the inverse kinematics (eqn 83) and its exact derivatives: with
x_B(theta) the slider pin, x_B' and x_B'' its derivatives (sc_model.mechanism.slider_kinematics),

    theta_d      = the branch's solution of x_B(theta_d) = X_d - l'
    theta_dot_d  = X_d' / x_B'(theta_d)
    theta_ddot_d = (X_d'' - x_B''(theta_d) theta_dot_d^2) / x_B'(theta_d)

The map is one-to-one only between the dead centres (x_B' = 0 there): targets closer than
``STROKE_MARGIN`` to either end of the stroke are refused.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sc_model.inverse_kinematics import crank_angle_for_slider, slider_stroke
from sc_model.mechanism import slider_kinematics
from sc_model.params import PlantParams

STROKE_MARGIN = 0.005  # [m] kept from each dead centre: |x_B'| stays >= ~ sqrt(2 r margin) there


class SliderSetpoint(NamedTuple):
    """Desired slider position [m], speed [m/s] and acceleration [m/s^2] at one time."""

    position: float
    velocity: float
    acceleration: float


class CrankSetpoint(NamedTuple):
    """Desired crank angle [rad], speed [rad/s] and acceleration [rad/s^2] (theta_d, its derivatives)."""

    angle: float
    speed: float
    acceleration: float


def _minimum_jerk(tau: float) -> tuple[float, float, float]:
    """s, ds/dtau, d2s/dtau2 of the quintic 10 tau^3 - 15 tau^4 + 6 tau^5, held at 0 and 1 outside [0, 1]."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    return (t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)), 30.0 * t2 * (1.0 - tau) ** 2,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau))


class PointToPoint(NamedTuple):
    """X0 -> X1 [m] in ``duration`` [s] from ``start`` [s]; duration 0 is a step to X1 at ``start``."""

    start_position: float
    target_position: float
    duration: float
    start: float = 0.0

    @property
    def end(self) -> float:
        """When the motion ends [s]."""
        return self.start + self.duration

    def at(self, time: float) -> SliderSetpoint:
        """The setpoint at ``time`` [s] (X0 before the start, X1 after the end)."""
        if self.duration <= 0.0:
            return SliderSetpoint(self.target_position if time >= self.start else self.start_position, 0.0, 0.0)
        s, ds, d2s = _minimum_jerk((time - self.start) / self.duration)
        span = self.target_position - self.start_position
        return SliderSetpoint(self.start_position + span * s, span * ds / self.duration,
                              span * d2s / (self.duration * self.duration))


class Stop(NamedTuple):
    """From (position, velocity, acceleration) at ``start`` to rest at ``stop_position`` in ``duration`` [s]: the
    quintic with those six boundary values (a cancelled motion's deceleration)."""

    start_position: float
    start_velocity: float
    start_acceleration: float
    stop_position: float
    duration: float
    start: float = 0.0

    @property
    def end(self) -> float:
        return self.start + self.duration

    def at(self, time: float) -> SliderSetpoint:
        tau = min(max(time - self.start, 0.0), self.duration)
        if tau >= self.duration:
            return SliderSetpoint(self.stop_position, 0.0, 0.0)
        T, x0, v0, a0 = self.duration, self.start_position, self.start_velocity, self.start_acceleration
        h = self.stop_position - x0
        # x = x0 + v0 t + a0 t^2 / 2 + c3 t^3 + c4 t^4 + c5 t^5 with x(T) = x1, v(T) = a(T) = 0
        c3 = (20.0 * h - 12.0 * v0 * T - 3.0 * a0 * T * T) / (2.0 * T**3)
        c4 = (-30.0 * h + 16.0 * v0 * T + 3.0 * a0 * T * T) / (2.0 * T**4)
        c5 = (12.0 * h - 6.0 * v0 * T - a0 * T * T) / (2.0 * T**5)
        t = tau
        return SliderSetpoint(x0 + t * (v0 + t * (0.5 * a0 + t * (c3 + t * (c4 + t * c5)))),
                              v0 + t * (a0 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5))),
                              a0 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5)))


class Reciprocation(NamedTuple):
    """X0 -> X_far -> X0 [m] once per ``period`` [s] (two minimum-jerk strokes), ``cycles`` times from ``start``."""

    start_position: float
    far_position: float
    period: float
    cycles: int
    start: float = 0.0

    @property
    def end(self) -> float:
        return self.start + self.period * self.cycles

    def at(self, time: float) -> SliderSetpoint:
        """The setpoint at ``time`` [s] (X0 before the start and after the last cycle)."""
        elapsed = time - self.start
        if elapsed <= 0.0 or elapsed >= self.period * self.cycles:
            return SliderSetpoint(self.start_position, 0.0, 0.0)
        half = 0.5 * self.period
        phase = math.fmod(elapsed, self.period)
        outward = phase < half
        stroke = PointToPoint(self.start_position if outward else self.far_position,
                              self.far_position if outward else self.start_position, half)
        return stroke.at(phase if outward else phase - half)


def check_target(position: float, p: PlantParams, margin: float = STROKE_MARGIN) -> None:
    """ValueError naming the range when ``position`` [m] is not inside the stroke by ``margin``."""
    lo, hi = slider_stroke(p)
    if not (math.isfinite(position) and lo + margin <= position <= hi - margin):
        raise ValueError(f"slider position {position} m is outside the stroke kept {margin * 1e3:g} mm from its dead "
                         f"centres [{lo + margin:.4f}, {hi - margin:.4f}] m")


def crank_setpoint(setpoint: SliderSetpoint, p: PlantParams, branch_angle: float) -> CrankSetpoint:
    """theta_d and its exact derivatives for a slider setpoint, on the half-turn of ``branch_angle``."""
    angle = crank_angle_for_slider(setpoint.position, p, branch_angle)
    kin = slider_kinematics(angle, p)
    speed = setpoint.velocity / kin.dx_b
    return CrankSetpoint(angle, speed, (setpoint.acceleration - kin.d2x_b * speed * speed) / kin.dx_b)
