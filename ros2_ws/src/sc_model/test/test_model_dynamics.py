"""Energy balance, RK4 convergence and motor behaviour of the integrated plant."""

import math

import pytest
from sc_model.mechanism import kinetic_energy, slider_total_mass
from sc_model.motor import electromagnetic_torque, magnetic_energy
from sc_model.plant import PlantState, advance, initial_state, measure_drive, rk4_step
from sc_model.protection import SAFE_DUTIES
from sc_model.transforms import clarke, inverse_clarke, inverse_park, park
from sc_plant.config import load_plant_params

NOMINAL = load_plant_params()
LOSSLESS = load_plant_params(friction_coefficient=0.0, rotor_damping=0.0, external_force=0.0)
TC = 1.0 / 5000.0  # current-loop period [s]


# The mechanism alone: a motor without magnet (no torque, no back-EMF) at zero voltage carries no current.
UNPOWERED = LOSSLESS._replace(torque_constant=0.0)


def test_free_motion_conserves_kinetic_energy_over_3_s():
    # mu = 0, Bm = 0, F_E = 0, no motor torque: the crank turns freely through several revolutions.
    x = PlantState(4.712, 12.0, 0.0, 0.0)
    e0 = kinetic_energy(x[0], x[1], LOSSLESS)
    worst = 0.0
    for _ in range(int(3.0 / TC)):
        x, _ = advance(x, SAFE_DUTIES, TC, 2, UNPOWERED)  # the plant's RK4 sub-step at the default rates
        assert (x.i_d, x.i_q) == (0.0, 0.0)
        worst = max(worst, abs(kinetic_energy(x[0], x[1], LOSSLESS) - e0) / e0)
    assert x[0] - 4.712 > 4 * math.pi  # it really went round
    assert worst < 1e-8  # stated bound: relative drift below 1e-8 over 3 s


def test_driven_motion_balances_electrical_energy():
    # Electrical input = copper losses + stored magnetic energy + kinetic energy (mu = Bm = F_E = 0).
    p = LOSSLESS
    v_alpha, v_beta = 20.0, -5.0
    h = 2e-5
    x = (4.712, 0.0, 0.0, 0.0)

    def power(x):  # (input power, copper loss) [W]
        theta_e = p.pole_pairs * p.gear_ratio * x[0]
        i_alpha, i_beta = inverse_park(x[2], x[3], theta_e)
        return 1.5 * (v_alpha * i_alpha + v_beta * i_beta), 1.5 * p.stator_resistance * (x[2] ** 2 + x[3] ** 2)

    e_in = loss = 0.0
    pin0, loss0 = power(x)
    for _ in range(int(0.4 / h)):
        x = rk4_step(x, h, v_alpha, v_beta, p)
        pin1, loss1 = power(x)
        e_in += 0.5 * h * (pin0 + pin1)
        loss += 0.5 * h * (loss0 + loss1)
        pin0, loss0 = pin1, loss1
    stored = kinetic_energy(x[0], x[1], p) + magnetic_energy(x[2], x[3], p)
    assert stored > 1.0  # a real exchange of energy took place
    assert e_in == pytest.approx(stored + loss, rel=1e-5)


def _run(substeps, duration=0.5, p=NOMINAL):
    state = initial_state(4.712)
    duties = (0.5, 0.48, 0.52)  # a fixed voltage vector on the q axis at theta = 4.712: it drives the crank
    for _ in range(int(duration / TC)):
        state, _ = advance(state, duties, TC, substeps, p)
    return state


def test_rk4_converges_when_the_step_is_halved():
    # Sub-steps per 200 us period: 2 (the default), 4, 8 against a 16 sub-step reference.
    ref = _run(16)
    err = {n: abs(_run(n).crank_angle - ref.crank_angle) for n in (2, 4, 8)}
    assert abs(ref.crank_angle - 4.712) > 0.5  # it moved
    assert err[2] < 1e-6  # stated tolerance on theta [rad] after 0.5 s at the default 2 sub-steps
    assert err[4] < err[2] / 8 and err[8] < err[4] / 8  # (at least) fourth-order convergence
    assert abs(_run(2).i_q - ref.i_q) < 1e-4


def test_torque_is_kt_iq_with_field_orientation():
    assert electromagnetic_torque(0.0, 2.0, NOMINAL) == pytest.approx(2.0 * NOMINAL.torque_constant, rel=1e-12)


def test_transforms_round_trip():
    for theta_e in (0.0, 0.7, 2.5, 5.9):
        a, b, c = inverse_clarke(*inverse_park(1.3, -2.1, theta_e))
        assert a + b + c == pytest.approx(0.0, abs=1e-12)
        d, q = park(*clarke(a, b, c), theta_e)
        assert (d, q) == pytest.approx((1.3, -2.1), abs=1e-12)


def test_measured_phase_currents_follow_the_dq_state():
    state = PlantState(4.712, 3.0, 0.0, 2.0)
    m = measure_drive(state, NOMINAL)
    d, q = park(*clarke(m.i_a, m.i_b, m.i_c), m.electrical_angle)
    assert (d, q) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert m.rotor_speed == pytest.approx(3.0)
    assert 0.0 <= m.electrical_angle < 2 * math.pi


def test_friction_opposes_motion_and_load_adds_inertia():
    moving = PlantState(4.712, 1.0, 0.0, 0.0)
    p_friction = NOMINAL._replace(rotor_damping=0.0)
    after, _ = advance(moving, (0.5, 0.5, 0.5), TC, 2, p_friction)
    assert after.crank_speed < moving.crank_speed
    loaded = load_plant_params(load_mass=1.4)
    assert slider_total_mass(loaded) == pytest.approx(3.2)
