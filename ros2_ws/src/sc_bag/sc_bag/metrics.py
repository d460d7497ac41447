"""Step-response and tracking metrics of a run (pure numpy; times in s).

    rise time        10 % -> 90 % of the step, linear interpolation between samples
    settling time    from t[0] until the response enters and stays in the +-2 % band of the step
    overshoot        largest excursion beyond the target, in % of the step
    IAE, ISE         integral of |e| and e^2 (trapezoid rule)
    S settle time    from t[0] until |S| enters and stays below 1 % of |S(0)|
"""

from __future__ import annotations

import math

import numpy as np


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
    """Rise time, settling time [s] and overshoot [%] of the response y(t) from y[0] to ``target``."""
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
    """IAE = int |e| dt and ISE = int e^2 dt."""
    t, e = np.asarray(t, float), np.asarray(e, float)
    return {"iae": float(np.trapezoid(np.abs(e), t)), "ise": float(np.trapezoid(e * e, t))}


def surface_settle_time(t: np.ndarray, s: np.ndarray, fraction: float = 0.01) -> float:
    """Time from t[0] until |S| enters and stays below ``fraction`` |S(0)|."""
    t, s = np.asarray(t, float), np.asarray(s, float)
    return _enters_and_stays(t, np.abs(s) < fraction * abs(s[0])) - t[0]


def effort_metrics(iq_ref: np.ndarray) -> dict[str, float]:
    """Peak |iq*| and RMS iq* [A]."""
    iq_ref = np.asarray(iq_ref, float)
    return {"peak_iq_ref": float(np.abs(iq_ref).max()), "rms_iq_ref": float(np.sqrt(np.mean(iq_ref * iq_ref)))}
