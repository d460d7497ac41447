"""A commanded slider motion (a MoveSlider goal) from its plan to its result: pure Python, no ROS.

The controller asks :class:`Motion` for the crank setpoint at every sample, tells it what the slider
did, and publishes what it says: feedback, and at the end the result. A motion is refused before it
starts (:func:`plan`, ValueError with the reason) when a value is not finite, the target is outside the
stroke (sc_model.trajectory), the duration is negative or shorter than MIN_DURATION (and not 0, a step), the
tolerance negative, the profile unknown, the motion would end after LATEST_TIME, or the peak current the
nominal model predicts along the planned trajectory (the law's feed-forward with no error) exceeds the
current limit. Once the profile has ended the slider must be within the tolerance in SETTLE_TIME
(STEP_SETTLE_TIME after a step).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from sc_model.inverse_kinematics import slider_stroke
from sc_model.metrics import TrackingErrors, final_error
from sc_model.trajectory import (
    STROKE_MARGIN,
    CrankSetpoint,
    PointToPoint,
    Reciprocation,
    SliderSetpoint,
    Stop,
    check_target,
    crank_setpoint,
)

from sc_controller.laws.computed_torque import nominal_model

PROFILES = ("point_to_point", "reciprocate")
DEFAULT_TOLERANCE = 0.5e-3  # [m]
SETTLE_TIME = 0.5  # [s] after the profile's end, to come within the tolerance
STEP_SETTLE_TIME = 2.0  # [s] after a step (duration 0): the law's own response, S -> 0 then e ~ exp(-lambda_e t)
STOP_TIME = 0.2  # [s] a cancelled motion takes to come to rest
FOREVER = 10**9  # reciprocation cycles "until cancelled"
# [s] the shortest motion that is not a step (duration 0): at the position loop's 1 kHz (position_loop_rate) a
# shorter one falls between two samples, a step whose planned trajectory no sample follows (and one of 1e-200 s
# divides by zero in the plan, a reciprocation of that period "arrives" at once).
MIN_DURATION = 1e-3
LATEST_TIME = 2**31 - 1  # [s] the latest simulated time a ROS time stamp carries (builtin_interfaces/Time: int32 sec)


class MotionResult(NamedTuple):
    """What a motion ends with (MoveSlider's result; the metrics of sc_model.metrics, over the motion's samples)."""

    succeeded: bool
    final_error: float  # [m]
    rms_tracking_error: float  # [m]
    max_tracking_error: float  # [m]
    peak_current: float  # [A]
    message: str


def plan(profile: str, start_position: float, target_position: float, duration: float, cycles: int,
         start: float, model, tolerance: float = 0.0):
    """The slider motion of a goal starting at ``start`` [s] from ``start_position`` [m]; ValueError if refused.

    ``model``: the nominal PlantParams (for the stroke); ``tolerance`` [m]: the goal's, checked."""
    profile = profile or "point_to_point"
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r} (one of {', '.join(PROFILES)})")
    for name, value in (("target_position", target_position), ("duration", duration), ("start_time", start),
                        ("tolerance", tolerance)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    if duration < 0.0:
        raise ValueError(f"duration must be >= 0, got {duration}")
    if 0.0 < duration < MIN_DURATION:
        raise ValueError(f"duration must be 0 (a step) or at least {MIN_DURATION * 1e3:g} ms, got {duration}")
    if tolerance < 0.0:
        raise ValueError(f"tolerance must be >= 0 (0: {DEFAULT_TOLERANCE * 1e3:g} mm), got {tolerance}")
    check_target(target_position, model)
    if profile == "reciprocate" and duration <= 0.0:
        raise ValueError("a reciprocation needs a period (duration > 0)")
    end = start + duration * (cycles if profile == "reciprocate" and cycles else 1)  # (until cancelled: a period)
    if end > LATEST_TIME:
        raise ValueError(f"the motion would end at {end:.6g} s of simulated time, after the latest a ROS time stamp "
                         f"carries ({LATEST_TIME} s)")
    if profile == "reciprocate":
        return Reciprocation(start_position, target_position, duration, cycles or FOREVER, start)
    return PointToPoint(start_position, target_position, duration, start)


def predicted_peak_current(motion, model, packed, gains, branch_angle: float, samples: int = 400) -> float:
    """Peak |iq*| of the law's feed-forward along the planned crank trajectory (no error: S = 0) [A].

    A step has no trajectory to follow: its peak is the first sample's K lambda_e |e(0)|."""
    if isinstance(motion, PointToPoint) and motion.duration <= 0.0:
        start = crank_setpoint(SliderSetpoint(motion.start_position, 0.0, 0.0), model, branch_angle)
        end = crank_setpoint(SliderSetpoint(motion.target_position, 0.0, 0.0), model, branch_angle)
        return gains.k_gain * gains.lambda_e * abs(end.angle - start.angle)
    last = motion.end
    if isinstance(motion, Reciprocation):  # the pattern repeats: its first two cycles say it all
        last = min(motion.end, motion.start + 2.0 * motion.period)
    peak = 0.0
    for time in np.linspace(motion.start, last, samples):
        c = crank_setpoint(motion.at(time), model, branch_angle)
        m = nominal_model(c.angle, c.speed, packed)
        alpha = 1.0 / m.g_n
        peak = max(peak, abs(alpha * c.acceleration - alpha * m.f_n - alpha * m.w_n))  # u with beta, gamma nominal
    return peak


class Motion:
    """One goal's motion, sample by sample."""

    def __init__(self, motion, tolerance: float, model, branch_angle: float) -> None:
        self.motion, self.model, self.branch_angle = motion, model, branch_angle
        self.tolerance = tolerance if tolerance > 0.0 else DEFAULT_TOLERANCE
        self.tracking = TrackingErrors()  # over the samples from the motion's start to its result
        self.desired = SliderSetpoint(motion.start_position, 0.0, 0.0)
        self.cancelled = False

    @property
    def target_position(self) -> float:
        """Where the motion ends [m]."""
        if isinstance(self.motion, Stop):
            return self.motion.stop_position
        return self.motion.target_position if isinstance(self.motion, PointToPoint) else self.motion.start_position

    def setpoint(self, time: float) -> CrankSetpoint:
        """theta_d and its derivatives at the sample ``time`` [s]."""
        self.desired = self.motion.at(time)
        return crank_setpoint(self.desired, self.model, self.branch_angle)

    def progress(self, time: float) -> float:
        """0 .. 1 of the motion's time (of the present cycle for a reciprocation until cancelled)."""
        m = self.motion
        if isinstance(m, Reciprocation) and m.cycles == FOREVER:
            return min(1.0, max(0.0, math.fmod(max(time - m.start, 0.0), m.period) / m.period))
        span = m.end - m.start
        return 1.0 if span <= 0.0 else min(1.0, max(0.0, (time - m.start) / span))

    def observe(self, time: float, position: float, iq_ref: float) -> MotionResult | None:
        """The slider's position [m] and the command [A] at ``time`` [s]; the result once the motion is over."""
        error = position - self.desired.position
        if time >= self.motion.start:
            self.tracking.add(error, iq_ref)
        if time < self.motion.end:
            return None
        final = final_error(position, self.target_position)
        if abs(final) <= self.tolerance:
            how = f"cancelled: held at {self.target_position:.4f} m" if self.cancelled else "arrived"
            return self._result(True, final, how)
        settle = STEP_SETTLE_TIME if isinstance(self.motion, PointToPoint) and self.motion.duration <= 0.0 \
            else SETTLE_TIME
        if time - self.motion.end >= settle:
            return self._result(False, final, f"not settled within {settle:g} s of the profile's end: "
                                              f"error {final * 1e3:+.3f} mm > {self.tolerance * 1e3:g} mm")
        return None

    def cancel(self, time: float) -> None:
        """Decelerate from the present setpoint to rest in STOP_TIME, and hold there."""
        d = self.desired
        stop = d.position + 0.5 * d.velocity * STOP_TIME
        lo, hi = self._stroke()
        self.motion = Stop(d.position, d.velocity, d.acceleration, min(hi, max(lo, stop)), STOP_TIME, time)
        self.cancelled = True

    def abort(self, position: float, reason: str) -> MotionResult:
        """The result of a motion ended from outside (preempted by a new goal)."""
        return self._result(False, final_error(position, self.desired.position), reason)

    def _stroke(self) -> tuple[float, float]:
        lo, hi = slider_stroke(self.model)
        return lo + STROKE_MARGIN, hi - STROKE_MARGIN

    def _result(self, succeeded: bool, final: float, message: str) -> MotionResult:
        t = self.tracking
        return MotionResult(succeeded, final, t.rms_tracking_error, t.max_tracking_error, t.peak_current, message)
