"""The metrics of a run, of a MoveSlider goal and of a study's scenario: each defined once, under the one name
`sc_bag analyze` (summary.json), the goals' results, the run report and the studies (scenarios.csv) give it.
Pure numpy and math, no ROS; times in s, positions in m, currents in A.

    final_error                  [m]  slider position minus its target at the last sample
    rms_tracking_error           [m]  RMS of the tracking error e = X - X_d over the samples given (a goal's: from
                                      its first sample to its last, both included)
    max_tracking_error           [m]  largest |e| over the same samples
    peak_current                 [A]  largest |iq*| over the same samples (a goal's; MoveSlider's result)
    peak_iq_ref, rms_iq_ref      [A]  largest |iq*| and RMS of iq* over a whole run
    rise_time                    [s]  10 % -> 90 % of the step, linear interpolation between samples
    settling_time                [s]  from t[0] until the response enters and stays in the +-2 % band of the step
    overshoot_percent            [%]  largest excursion beyond the target, in % of the step
    iae, ise                          integral of |e| and e^2 over time (trapezoid rule) [unit of e times s, e^2 s]
    sliding_surface_settle_time  [s]  from t[0] until |S| enters and stays below 1 % of |S(0)|
    current_ripple               [A]  standard deviation of i_q over the last RIPPLE_WINDOW of a run
    saturation_time              [s]  time the unsaturated command |iq*| spends above the current limit
    error_envelope               [rad] the crank angle error's envelope (half its peak-to-peak) over the last
                                      GROWTH_WINDOW of a run (the crank's: the slider's position is bounded by the
                                      mechanism, a crank that spins away is not)
    error_envelope_growth        [-]  that envelope over the one of the window before
    unstable                          the loop lost stability: diverged, the crank more than pi off its setpoint
                                      in the last GROWTH_WINDOW, or the error's envelope over it above GROWTH_FLOOR
                                      (a settled error's ripple, an encoder's counts, do not count) and either
                                      above GROWTH_LARGE (a current-limited loop's limit cycle neither grows nor
                                      dies) or not smaller than over the window before: error_envelope_growth >= 1.
                                      A periodic motion
                                      repeats its tracking error: there the error's change over one period of the
                                      motion, e(t) - e(t - T), is what must not grow

A goal's tracking is accumulated sample by sample in the controller (it never holds the trace) and computed from
the recorded series in analyze and the studies, both by :class:`TrackingErrors`: the same rule, written once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RIPPLE_WINDOW = 1.0  # [s] at the end of a run over which current_ripple is taken
GROWTH_WINDOW = 1.0  # [s] the windows error_envelope_growth compares
GROWTH_FLOOR = 1e-3  # [rad] an envelope below 1 mrad (~0.1 mm of the slider) is no oscillation of the loop's
GROWTH_LARGE = 0.1  # [rad] (~10 mm of the slider) an envelope this large at a run's end is a loop that does not hold


def final_error(position: float, target: float) -> float:
    """The slider's final error [m]: its position minus its target [m], both at the last sample."""
    return float(position - target)


def root_mean_square(sum_of_squares: float, samples: int) -> float:
    """The RMS of ``samples`` values whose squares add up to ``sum_of_squares`` (0.0 for no sample)."""
    return math.sqrt(sum_of_squares / samples) if samples else 0.0


def peak(values: np.ndarray) -> float:
    """The largest absolute value of a series (of iq* [A]: its peak current)."""
    return float(np.max(np.abs(np.asarray(values, float))))


@dataclass
class TrackingErrors:
    """A goal's tracking [m] and current [A], accumulated sample by sample (:meth:`add`) or from its series
    (:meth:`of`): rms_tracking_error, max_tracking_error and peak_current over the samples given.

    The sum of squares of a series is numpy's (pairwise) sum, of samples added one by one the running sum: the
    two agree to rounding (~1e-16 relative), each as it was computed before there was one rule."""

    sum_of_squares: float = 0.0  # [m^2]
    samples: int = 0
    max_tracking_error: float = 0.0  # [m] largest |X - X_d|
    peak_current: float = 0.0  # [A] largest |iq*|

    def add(self, error: float, iq_ref: float) -> None:
        """One sample: its tracking error X - X_d [m] and current command iq* [A]."""
        self.sum_of_squares += error * error
        self.samples += 1
        self.max_tracking_error = max(self.max_tracking_error, abs(error))
        self.peak_current = max(self.peak_current, abs(iq_ref))

    @classmethod
    def of(cls, error: np.ndarray, iq_ref: np.ndarray) -> TrackingErrors:
        """The tracking of the samples of ``error`` (X - X_d [m]) and ``iq_ref`` [A] (none: all zero)."""
        error = np.asarray(error, float)
        if error.size == 0:
            return cls()
        return cls(float(np.sum(error * error)), int(error.size), peak(error), peak(iq_ref))

    @property
    def rms_tracking_error(self) -> float:
        """The RMS of X - X_d over the samples [m] (0.0 for none)."""
        return root_mean_square(self.sum_of_squares, self.samples)

    def metrics(self) -> dict[str, float]:
        """rms_tracking_error, max_tracking_error [m] and peak_current [A]."""
        return {"rms_tracking_error": self.rms_tracking_error, "max_tracking_error": self.max_tracking_error,
                "peak_current": self.peak_current}


def _crossing(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """First time x reaches ``level`` (x rising from below), interpolated; nan if never."""
    above = np.nonzero(x >= level)[0]
    if above.size == 0:
        return math.nan
    i = above[0]
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - x[i - 1]) * (t[i] - t[i - 1]) / (x[i] - x[i - 1]))


def _enters_and_stays(t: np.ndarray, inside: np.ndarray) -> float:
    """Time of the first sample from which ``inside`` holds to the end; nan if it never does."""
    if not inside[-1]:
        return math.nan
    outside = np.nonzero(~inside)[0]
    return float(t[0] if outside.size == 0 else t[outside[-1] + 1])


def step_metrics(t: np.ndarray, y: np.ndarray, target: float, band: float = 0.02) -> dict[str, float]:
    """rise_time, settling_time [s] and overshoot_percent [%] of the response y(t) from y[0] to ``target``."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    step = target - y[0]
    if step == 0.0:
        return {"rise_time": math.nan, "settling_time": math.nan, "overshoot_percent": math.nan}
    progress = (y - y[0]) / step  # 0 at the start, 1 at the target
    rise = _crossing(t, progress, 0.9) - _crossing(t, progress, 0.1)
    settling = _enters_and_stays(t, np.abs(progress - 1.0) <= band) - t[0]
    overshoot = max(0.0, float(progress.max()) - 1.0) * 100.0
    return {"rise_time": rise, "settling_time": settling, "overshoot_percent": overshoot}


def integral_errors(t: np.ndarray, e: np.ndarray) -> dict[str, float]:
    """iae = int |e| dt and ise = int e^2 dt (trapezoid rule; t [s])."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    return {"iae": float(np.trapezoid(np.abs(e), t)), "ise": float(np.trapezoid(e * e, t))}


def surface_settle_time(t: np.ndarray, s: np.ndarray, fraction: float = 0.01) -> float:
    """sliding_surface_settle_time [s]: from t[0] until |S| enters and stays below ``fraction`` |S(0)|."""
    t, s = np.asarray(t, float), np.asarray(s, float)
    return _enters_and_stays(t, np.abs(s) < fraction * abs(s[0])) - t[0]


def effort_metrics(iq_ref: np.ndarray) -> dict[str, float]:
    """peak_iq_ref (largest |iq*|) and rms_iq_ref [A] of a run's current command."""
    iq_ref = np.asarray(iq_ref, float)
    return {"peak_iq_ref": peak(iq_ref), "rms_iq_ref": root_mean_square(float(np.sum(iq_ref * iq_ref)), iq_ref.size)}


def current_ripple(t: np.ndarray, i_q: np.ndarray, window: float = RIPPLE_WINDOW) -> float:
    """The standard deviation of the measured i_q [A] over the last ``window`` [s] of a run."""
    t = np.asarray(t, float)
    return float(np.std(np.asarray(i_q, float)[t >= t[-1] - window]))


def saturation_time(t: np.ndarray, iq_ref_unsaturated: np.ndarray, current_limit: float) -> float:
    """The time [s] the unsaturated command |iq*| [A] spends above ``current_limit`` [A] (samples of a uniform
    t [s] times its step)."""
    t = np.asarray(t, float)
    if len(t) <= 1:
        return 0.0
    return float(np.count_nonzero(np.abs(np.asarray(iq_ref_unsaturated, float)) > current_limit) * (t[1] - t[0]))


def error_envelope_growth(t: np.ndarray, e: np.ndarray, window: float = GROWTH_WINDOW) -> tuple[float, float]:
    """(the error's envelope over the last ``window`` [s] of the run, its growth over the window before: the
    ratio of the two envelopes [-]; inf from a zero one). The envelope is half the peak-to-peak [unit of e].
    NaN, NaN for a run shorter than two windows."""
    end = t[-1]
    last, before = e[t > end - window], e[(t > end - 2 * window) & (t <= end - window)]
    if t[-1] - t[0] < 2 * window - 1e-9 or not len(last) or not len(before):
        return math.nan, math.nan
    envelope = 0.5 * float(np.ptp(last))
    previous = 0.5 * float(np.ptp(before))
    return envelope, (envelope / previous if previous > 0.0 else (math.inf if envelope > 0.0 else 1.0))


def unstable(t: np.ndarray, e: np.ndarray, diverged: bool, period: float = 0.0) -> bool:
    """True when the loop lost stability (see the module's table): ``diverged``, the crank angle error ``e`` [rad]
    beyond pi in the last window, or its envelope not shrinking; ``period`` [s] > 0: of a periodic motion, whose
    error's change over one period is taken instead."""
    if diverged or not np.all(np.isfinite(e)):
        return True
    if np.max(np.abs(e[t > t[-1] - GROWTH_WINDOW])) > math.pi:
        return True
    if period > 0.0:
        lag = int(round(period / (t[1] - t[0])))
        t, e = t[lag:], e[lag:] - e[:-lag]
    envelope, growth = error_envelope_growth(t, e)
    return bool(envelope > GROWTH_FLOOR and (envelope > GROWTH_LARGE or growth >= 1.0))
