"""The slider's stroke and the crank angle for a slider target (paper eqn 83); plain Python, no kernels.

With x_B* = X* - l', cos theta* = (x_B*^2 + r^2 - l^2) / (2 r x_B*): two crank angles reach each
slider position inside the stroke, one on each half-turn between the dead centres.
"""

from __future__ import annotations

import math

from sc_model.params import PlantParams

TWO_PI = 2.0 * math.pi


def slider_stroke(p: PlantParams) -> tuple[float, float]:
    """Reachable slider positions (X_min, X_max) [m]: theta = pi and theta = 0."""
    return (p.rod_length - p.crank_pin_radius + p.slider_offset, p.rod_length + p.crank_pin_radius + p.slider_offset)


def crank_angle_for_slider(target_position: float, p: PlantParams, branch_angle: float) -> float:
    """Inverse kinematics, eqn 83: the crank angle theta* [rad] that puts the slider at X* [m].

    cos theta* = (x_B*^2 + r^2 - l^2) / (2 r x_B*) with x_B* = X* - l'. Of the two solutions the
    one on the half-turn of ``branch_angle`` is returned: in (pi, 2 pi) when sin(branch) < 0
    (the paper's motion, theta* = 2 pi - arccos), else in [0, pi]. Raises ValueError for a
    target outside the stroke.
    """
    lo, hi = slider_stroke(p)
    if not (math.isfinite(target_position) and lo <= target_position <= hi):
        raise ValueError(f"target slider position {target_position} m is outside the stroke [{lo:.4f}, {hi:.4f}] m")
    r, l = p.crank_pin_radius, p.rod_length
    x_b = target_position - p.slider_offset
    cos_theta = min(1.0, max(-1.0, (x_b * x_b + r * r - l * l) / (2.0 * r * x_b)))
    principal = math.acos(cos_theta)
    return TWO_PI - principal if math.sin(branch_angle) < 0.0 else principal
