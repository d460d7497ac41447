"""Mechanism kinematics and inertia against the paper's check values and finite differences."""

import math

import pytest
from sc_model.inverse_kinematics import crank_angle_for_slider, slider_stroke
from sc_model.mechanism import generalised_inertia, slider_kinematics, slider_position
from sc_plant.config import load_plant_params

P = load_plant_params()
ANGLES = [0.3, 1.2, 2.0, 3.0, 3.5, 4.712, 5.2, 5.76, 6.1]


def test_check_values_of_the_paper():
    # docs/model.md: theta = 4.712 rad gives X = 0.3431 m; X* = 0.4425 m gives theta* = 5.760 rad.
    assert slider_position(4.712, P) == pytest.approx(0.3431, abs=5e-5)
    assert crank_angle_for_slider(0.4425, P, branch_angle=4.712) == pytest.approx(5.760, abs=5e-4)
    # The paper's task: a 0.1 m stroke from theta = 4.712 rad to theta* = 5.760 rad.
    assert slider_position(5.760, P) - slider_position(4.712, P) == pytest.approx(0.1, abs=1e-3)


@pytest.mark.parametrize("theta", ANGLES)
def test_slider_derivatives_match_finite_differences(theta):
    h = 1e-6
    kin = slider_kinematics(theta, P)
    fd1 = (slider_kinematics(theta + h, P).x_b - slider_kinematics(theta - h, P).x_b) / (2 * h)
    fd2 = (slider_kinematics(theta + h, P).dx_b - slider_kinematics(theta - h, P).dx_b) / (2 * h)
    assert kin.dx_b == pytest.approx(fd1, rel=1e-7, abs=1e-10)
    assert kin.d2x_b == pytest.approx(fd2, rel=1e-7, abs=1e-10)


@pytest.mark.parametrize("theta", ANGLES)
@pytest.mark.parametrize("load_mass", [0.0, 1.4])
def test_inertia_derivative_matches_finite_differences(theta, load_mass):
    p = load_plant_params(load_mass=load_mass)
    h = 1e-6
    fd = (generalised_inertia(theta + h, p).J - generalised_inertia(theta - h, p).J) / (2 * h)
    assert generalised_inertia(theta, p).dJ == pytest.approx(fd, rel=1e-7, abs=1e-11)


def test_inertia_at_dead_centre_is_crank_rotor_and_rod():
    # At theta = 0 the slider does not move (x_B' = 0): J = m1 R^2/2 + n^2 Jm + m2 (r/2)^2 + I2 k^2.
    k = P.crank_pin_radius / P.rod_length
    expected = (
        0.5 * P.crank_mass * P.crank_disc_radius**2 + P.rotor_inertia
        + P.rod_mass * (P.crank_pin_radius / 2) ** 2 + P.rod_mass * P.rod_length**2 / 12 * k**2
    )
    assert generalised_inertia(0.0, P).J == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("theta", [3.3, 4.0, 4.712, 5.5, 6.2])
def test_inverse_kinematics_round_trip_on_the_lower_branch(theta):
    x = slider_position(theta, P)
    assert crank_angle_for_slider(x, P, branch_angle=4.712) == pytest.approx(theta, abs=1e-9)


def test_inverse_kinematics_upper_branch():
    x = slider_position(1.0, P)
    assert crank_angle_for_slider(x, P, branch_angle=1.5) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("target", [0.0, 0.25, 0.47, -1.0, math.nan, math.inf])
def test_unreachable_target_is_rejected(target):
    lo, hi = slider_stroke(P)
    assert not lo <= target <= hi
    with pytest.raises(ValueError, match="outside the stroke"):
        crank_angle_for_slider(target, P, branch_angle=4.712)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="crank_pin_radius"):
        load_plant_params(crank_pin_radius=0.4)
    with pytest.raises(ValueError, match="load_mass"):
        load_plant_params(load_mass=-1.0)
    with pytest.raises(ValueError, match="finite"):
        load_plant_params(friction_coefficient=math.nan)
