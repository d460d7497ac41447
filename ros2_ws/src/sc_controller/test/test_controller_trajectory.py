"""Slider motions and their crank trajectories (sc_model.trajectory): end values, exact derivatives against
finite differences, the refused range."""

import math

import numpy as np
import pytest
from sc_model.inverse_kinematics import slider_stroke
from sc_model.mechanism import slider_position
from sc_model.params import nominal
from sc_model.trajectory import (
    STROKE_MARGIN,
    PointToPoint,
    Reciprocation,
    SliderSetpoint,
    check_target,
    crank_setpoint,
)
from sc_plant.config import load_plant_params

P = nominal(load_plant_params())
BRANCH = 4.712  # the paper's start: the half-turn (pi, 2 pi)
MOVE = PointToPoint(0.343, 0.4425, 0.5, start=0.1)
SWING = Reciprocation(0.343, 0.4425, 1.0, 4, start=0.2)


def _times(motion) -> list[float]:
    """Times inside the motion, away from the turns of a reciprocation (where the jerk jumps: a central
    difference across one is off by jerk * h)."""
    half = getattr(motion, "period", 2.0 * getattr(motion, "duration", 1.0)) / 2.0
    times = np.linspace(motion.start + 0.01, motion.end - 0.01, 37)
    return [t for t in times if 1e-3 < math.fmod(t - motion.start, half) < half - 1e-3]


@pytest.mark.parametrize("motion", [MOVE, SWING], ids=["point_to_point", "reciprocate"])
def test_motions_start_and_end_at_rest_where_they_should(motion):
    for time in (motion.start - 0.05, motion.start, motion.end, motion.end + 0.3):
        setpoint = motion.at(time)
        expected = motion.target_position if isinstance(motion, PointToPoint) and time >= motion.end else 0.343
        assert setpoint == pytest.approx(SliderSetpoint(expected, 0.0, 0.0), abs=1e-12)
    if isinstance(motion, Reciprocation):  # the far end at every half period
        for cycle in range(motion.cycles):
            assert motion.at(motion.start + (cycle + 0.5) * motion.period).position == pytest.approx(0.4425, abs=1e-12)
    else:
        assert motion.at(motion.start + 0.5 * motion.duration).position == pytest.approx(0.5 * (0.343 + 0.4425))


@pytest.mark.parametrize("motion", [MOVE, SWING], ids=["point_to_point", "reciprocate"])
def test_slider_derivatives_are_exact(motion):
    h = 1e-6
    for time in _times(motion):
        now, before, after = motion.at(time), motion.at(time - h), motion.at(time + h)
        assert now.velocity == pytest.approx((after.position - before.position) / (2 * h), rel=1e-6, abs=1e-9)
        assert now.acceleration == pytest.approx((after.velocity - before.velocity) / (2 * h), rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("motion", [MOVE, SWING], ids=["point_to_point", "reciprocate"])
def test_crank_trajectory_and_its_derivatives_are_exact(motion):
    h = 1e-6
    for time in _times(motion):
        now = crank_setpoint(motion.at(time), P, BRANCH)
        before, after = crank_setpoint(motion.at(time - h), P, BRANCH), crank_setpoint(motion.at(time + h), P, BRANCH)
        assert slider_position(now.angle, P) == pytest.approx(motion.at(time).position, abs=1e-12)
        assert math.pi < now.angle < 2 * math.pi  # the paper's branch throughout
        assert now.speed == pytest.approx((after.angle - before.angle) / (2 * h), rel=1e-6, abs=1e-8)
        assert now.acceleration == pytest.approx((after.speed - before.speed) / (2 * h), rel=1e-5, abs=1e-6)


def test_a_step_is_the_target_at_once():
    step = PointToPoint(0.343, 0.4425, 0.0, start=0.0)
    assert step.at(0.0) == SliderSetpoint(0.4425, 0.0, 0.0) and step.at(-1e-9).position == 0.343


@pytest.mark.parametrize("position", [float("nan"), float("inf"), 0.0, 1.0])
def test_targets_outside_the_stroke_are_refused(position):
    with pytest.raises(ValueError, match="outside the stroke"):
        check_target(position, P)


def test_the_stroke_margin_is_refused_and_just_inside_it_accepted():
    lo, hi = slider_stroke(P)
    for position in (lo, hi, lo + 0.5 * STROKE_MARGIN, hi - 0.5 * STROKE_MARGIN):
        with pytest.raises(ValueError, match="dead"):
            check_target(position, P)
    check_target(lo + STROKE_MARGIN, P)
    check_target(hi - STROKE_MARGIN, P)
