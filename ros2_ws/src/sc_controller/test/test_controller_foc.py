"""FOC current loop on the pure plant model: step tracking, field orientation, voltage limit."""

import math

import pytest
from sc_controller.config import foc_gains, load_config, motor_model
from sc_controller.laws.foc import FocMemory, foc_step
from sc_controller.laws.svpwm import space_vector_duties
from sc_model.inverter import max_voltage, phase_voltages
from sc_model.plant import advance, initial_state, measure_drive
from sc_model.transforms import clarke
from sc_plant.config import load_plant_params

P = load_plant_params()
FOC = load_config("foc_node")
TC = 1.0 / 5000.0


def _simulate(iq_refs, gains):
    """Run FOC + plant for len(iq_refs) periods; return per-period (i_d, i_q, output)."""
    state, memory, rows = initial_state(4.712), FocMemory(), []
    for k, iq_ref in enumerate(iq_refs):
        m = measure_drive(state, P)
        out, memory = foc_step((m.i_a, m.i_b, m.i_c), m.electrical_angle, m.rotor_speed, P.dc_bus_voltage,
                               iq_ref, 0.0, k * TC, gains, memory)
        rows.append((out, memory))
        state, _ = advance(state, out.duties, TC, 2, P)
    return rows, state


def test_iq_step_is_tracked_within_a_few_periods_with_id_near_zero():
    gains = foc_gains(FOC, motor_model(FOC))
    rows, state = _simulate([3.0] * 20, gains)
    iq = [out.i_q for out, _ in rows] + [state.i_q]
    assert iq[0] == 0.0
    assert abs(iq[5] - 3.0) < 0.06  # within 2 % after 5 current-loop periods (1 ms)
    assert max(iq) < 3.0 * 1.05  # no significant overshoot
    assert all(abs(out.i_d) < 0.05 for out, _ in rows)  # field orientation holds
    assert abs(iq[-1] - 3.0) < 0.01


def test_voltage_limit_holds_and_integrators_do_not_wind_up():
    gains = foc_gains(FOC, motor_model(FOC))._replace(voltage_limit=10.0)
    saturating = [20.0] * 250  # 20 A needs 30 V in steady state: far beyond the 10 V limit
    rows, _ = _simulate(saturating + [1.0] * 50, gains)
    during = rows[:250]
    assert all(math.hypot(out.v_d, out.v_q) <= 10.0 + 1e-9 for out, _ in rows)
    assert sum(out.saturated for out, _ in during) > 240
    assert all(math.hypot(mem.integral_d, mem.integral_q) < 10.0 for _, mem in during)  # held, not growing
    after = [out.i_q for out, _ in rows[250:]]
    assert min(after) > 0.5  # no run-away undershoot when the reference drops
    assert abs(after[-1] - 1.0) < 0.02


def test_inverter_limit_applies_below_the_configured_limit():
    gains = foc_gains(FOC, motor_model(FOC))._replace(voltage_limit=1e6)
    rows, _ = _simulate([1000.0] * 5, gains)
    assert all(math.hypot(out.v_d, out.v_q) <= max_voltage(P.dc_bus_voltage) + 1e-9 for out, _ in rows)


@pytest.mark.parametrize("angle", [0.0, 0.4, 1.9, 3.3, 5.0])
def test_svpwm_duties_reproduce_the_voltage_vector(angle):
    v = 0.99 * max_voltage(P.dc_bus_voltage)
    v_alpha, v_beta = v * math.cos(angle), v * math.sin(angle)
    duties = space_vector_duties(v_alpha, v_beta, P.dc_bus_voltage)
    assert all(0.0 <= d <= 1.0 for d in duties)
    assert clarke(*phase_voltages(*duties, P.dc_bus_voltage)) == pytest.approx((v_alpha, v_beta), abs=1e-9)


def test_the_current_loop_holds_its_pi_at_rest_while_the_power_stage_is_off():
    from sc_controller.laws.foc import AT_REST, current_loop
    from sc_model.kernel import pack

    config = load_config("foc_node")
    gains = foc_gains(config, motor_model(config))
    wound = FocMemory(3.0, -2.0, 0.5, 0.25, False, 0.0)
    args = ((1.0, -0.5, -0.5), 0.3, 40.0, 300.0, 2.0, 0.0, 2e-4)
    assert current_loop(*args, False, pack(gains), wound) == foc_step(*args, gains, wound)
    assert current_loop(*args, True, pack(gains), wound) == foc_step(*args, gains, AT_REST)


def test_foc_nodes_current_loop_in_place_is_the_current_loop_bit_for_bit():
    """current_loop_in_place (foc_node's compiled call, its memory a record) = current_loop, sample by sample, through a
    saturation and a fault of the power stage."""
    import numpy as np
    from sc_controller.laws.foc import current_loop, current_loop_in_place
    from sc_model.kernel import pack

    gains = pack(foc_gains(FOC, motor_model(FOC)))
    memory, record, duties = FocMemory(), pack(FocMemory()), np.zeros(3)
    saturated = 0
    for k in range(60):
        i_abc = (2.0 * math.sin(0.3 * k), -1.0 * math.sin(0.3 * k), -1.0 * math.sin(0.3 * k))
        args = (0.1 * k, 40.0, 300.0, 20.0 if k < 30 else 1.0, 0.0, k * TC, 40 <= k < 45)
        out, memory = current_loop(i_abc, *args[:6], args[6], gains, memory)
        current_loop_in_place(*i_abc, *args, gains, record, duties)
        assert duties.tolist() == list(out.duties)
        assert tuple(record[0].tolist()) == tuple(memory)
        saturated += memory.saturated
    assert saturated > 0
