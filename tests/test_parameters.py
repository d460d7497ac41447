"""Run-time parameter changes from another process, through the nodes' parameter services."""

from __future__ import annotations

import math
import time

import pytest
from conftest import Probe, start_run_system
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from sc_interfaces.msg import ControllerState
from sensor_msgs.msg import JointState

# (node, parameter, bad value): each must be refused with a reason, the old value kept.
BAD_VALUES = [
    ("plant_node", "load_mass", -1.0),  # negative mass
    ("plant_node", "load_mass", math.nan),
    ("plant_node", "friction_coefficient", -0.1),
    ("plant_node", "external_force", math.inf),
    ("plant_node", "current_loop_rate", 1000.0),  # read-only while running
    ("position_controller_node", "lambda_e", 0.0),  # lambda_e <= 0
    ("position_controller_node", "lambda_e", -3.0),
    ("position_controller_node", "k_gain", math.nan),
    ("position_controller_node", "k_gain", "fast"),  # wrong type
    ("position_controller_node", "target_position", 0.6),  # outside the stroke: unreachable
    ("position_controller_node", "mode", "fuzzy"),
    ("position_controller_node", "current_limit", -1.0),
    ("position_controller_node", "eta_beta", math.inf),
    ("foc_node", "voltage_limit", math.nan),
    ("foc_node", "current_bandwidth", -5.0),
    ("foc_node", "kp", 3),  # an integer for a double
    ("plant_node", "load_mass", 1000.0),  # beyond the declared range
    ("plant_node", "rk4_substeps", 8),  # read-only
    ("plant_node", "external_force", "5 N"),  # wrong type
    ("position_controller_node", "target_position", math.nan),
    ("position_controller_node", "current_limit", 0.0),
    ("position_controller_node", "current_limit", 20.0),  # above the drive's over-current trip (12 A)
    ("position_controller_node", "mode_switch_fade", -0.1),
    ("position_controller_node", "mode", 3),  # wrong type
    ("foc_node", "voltage_limit", -1.0),
    ("foc_node", "ki", math.inf),
    ("foc_node", "lockstep", False),  # read-only
    ("foc_node", "link.latency", -0.001),  # the link's (sc_model.link): a negative latency
    ("position_controller_node", "link.sample_loss", 1.5),  # a probability above 1
    ("foc_node", "link.command_loss", math.nan),
    ("position_controller_node", "link.outage_ends", [0.5]),  # an end with no start
    ("foc_node", "link.outage_starts", ["soon"]),  # not an array of doubles
]


def _wait(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def test_gain_and_load_changes_take_effect_and_bad_values_are_refused(tmp_path):
    with Probe("param_probe") as probe:
        probe.record(JointState, "/joint_states")
        probe.record(ControllerState, "/controller/state")
        clients = {name: AsyncParameterClient(probe.node, name)
                   for name in ("plant_node", "position_controller_node", "foc_node")}
        run = start_run_system(tmp_path, "--controller", "adaptive", "--case", "nominal", "--duration", "4.0",
                               "--listen", "/joint_states", "--listen", "/controller/state")
        try:
            for client in clients.values():
                assert client.wait_for_services(timeout_sec=30.0)
            _wait(lambda: len(probe.messages["/joint_states"]) > 20, 60, "the run to start")
            # The two good changes, while the slider is still moving.
            for node, name, value in (("position_controller_node", "k_gain", 0.8), ("plant_node", "load_mass", 1.4)):
                result = probe.call(clients[node].set_parameters([Parameter(name, value=value)])).results[0]
                assert result.successful, result.reason
            # The bad values, each refused with its reason.
            reasons = []
            for node, name, value in BAD_VALUES:
                result = probe.call(clients[node].set_parameters([Parameter(name, value=value)])).results[0]
                assert not result.successful, (node, name, value)
                assert result.reason, (node, name, value)
                reasons.append(result.reason)
            # An atomic change with one bad member applies nothing.
            atomic = probe.call(clients["position_controller_node"].set_parameters_atomically(
                [Parameter("lambda_e", value=12.0), Parameter("target_position", value=0.9)]))
            assert not atomic.result.successful
            # The old values are still in force.
            kept = {
                "plant_node": {"load_mass": 1.4, "friction_coefficient": 0.1, "external_force": 0.0,
                               "current_loop_rate": 5000.0},
                "position_controller_node": {"lambda_e": 10.0, "k_gain": 0.8, "target_position": 0.4425,
                                             "mode": "adaptive", "current_limit": 8.0, "eta_beta": 1.0,
                                             "link.sample_loss": 0.0},
                "foc_node": {"voltage_limit": 179.0, "current_bandwidth": 500.0, "kp": 0.0, "link.latency": 0.0,
                             "link.command_loss": 0.0},
            }
            for node, expected in kept.items():
                got = probe.call(clients[node].get_parameters(list(expected))).values
                assert [parameter_value_to_python(v) for v in got] == list(expected.values()), node
            stdout, _ = run.communicate(timeout=120)
            assert run.returncode == 0, stdout
        finally:
            if run.poll() is None:
                run.terminate()
                run.communicate(timeout=30)
    assert len(BAD_VALUES) >= 20
    assert len(set(reasons)) >= 15  # reasons that say what is wrong, not one generic refusal
    states = probe.messages["/controller/state"]
    assert states[0].k_gain == 0.5 and states[-1].k_gain == 0.8  # the new gain is in force and published
    assert all(not (a.k_gain == 0.8 and b.k_gain == 0.5) for a, b in zip(states, states[1:], strict=False))
    # load_mass changes the slider's dry friction mu (m3 + load) g while it slides.
    mu_g = 0.1 * 9.81
    moving = [(m.header.stamp, abs(m.effort[1])) for m in probe.messages["/joint_states"] if abs(m.velocity[1]) > 1e-3]
    forces = [f for _, f in moving]
    assert forces[0] == pytest.approx(mu_g * 1.8, rel=1e-6)
    assert any(f == pytest.approx(mu_g * 3.2, rel=1e-6) for f in forces)
    assert forces[-1] == pytest.approx(mu_g * 3.2, rel=1e-6)
