"""Messages with NaN, infinite or out-of-range values are dropped and counted, never applied."""

from __future__ import annotations

import math
import time

import pytest
from conftest import Probe, run_system, start_run_system, wait_for_subscribers
from sc_interfaces.msg import CurrentCommand, DriveState, PwmCommand
from sc_runtime.qos import LOCKSTEP_QOS
from sc_system.reference_loop import make_setup, run_reference
from sensor_msgs.msg import JointState


def _pwm(a, b, c):
    msg = PwmCommand()
    msg.duty_a, msg.duty_b, msg.duty_c = a, b, c
    return msg


def _command(iq, id_=0.0):
    msg = CurrentCommand()
    msg.iq_ref, msg.id_ref = iq, id_
    return msg


def _joints(names, theta):
    msg = JointState()
    msg.name, msg.position, msg.velocity = names, [theta, 0.4], [0.0, 0.0]
    return msg


def _drive(i_a):
    msg = DriveState()
    msg.i_a, msg.dc_bus_voltage = i_a, 311.0
    return msg


BAD = {
    "/drive/pwm_command": (PwmCommand, [_pwm(math.nan, 0.5, 0.5), _pwm(0.5, math.inf, 0.5), _pwm(1.5, 0.5, 0.5),
                                         _pwm(0.5, 0.5, -0.2)]),
    "/drive/current_command": (CurrentCommand, [_command(math.nan), _command(0.0, -math.inf), _command(1e6)]),
    "/joint_states": (JointState, [_joints(["crank_joint", "slider_joint"], math.nan),
                                   _joints(["wheel", "slider_joint"], 4.9)]),
    "/drive/state": (DriveState, [_drive(math.nan), _drive(math.inf)]),
}
RECEIVER = {"/drive/pwm_command": "plant_node", "/drive/current_command": "foc_node",
            "/joint_states": "position_controller_node", "/drive/state": "foc_node"}


def test_bad_messages_are_dropped_counted_and_never_applied(tmp_path):
    with Probe("hostile_publisher") as probe:
        publishers = {topic: probe.node.create_publisher(t, topic, LOCKSTEP_QOS) for topic, (t, _) in BAD.items()}
        run = start_run_system(tmp_path, "--controller", "adaptive", "--case", "load", "--duration", "3.0")
        try:
            for pub in publishers.values():  # every receiver matched (transient-local: nothing is lost)
                wait_for_subscribers(pub, 1, 60.0)
            for _ in range(3):  # three bursts during the run
                for topic, (_, messages) in BAD.items():
                    for msg in messages:
                        publishers[topic].publish(msg)
                time.sleep(0.2)
            stdout, _ = run.communicate(timeout=120)
        finally:
            if run.poll() is None:
                run.terminate()
                run.communicate(timeout=30)
    assert run.returncode == 0, stdout
    import json

    reports = json.loads((tmp_path / "run.json").read_text())["reports"]
    for topic, (_, messages) in BAD.items():
        assert reports[RECEIVER[topic]]["dropped"][topic] == 3 * len(messages), topic
    assert "dropped messages" in stdout
    # Nothing was applied: the run equals the clean reference loop to the last bit.
    ref = run_reference(make_setup("adaptive", "load"), 3.0)
    final = reports["position_controller_node"]["metrics"]["final_slider_position"]
    assert final == pytest.approx(ref["slider_position"][-1], abs=1e-12)


def test_bad_command_line_gives_one_clear_line(tmp_path):
    result, _ = run_system(tmp_path, "--param", "plant.load_mass")
    assert result.returncode != 0
    assert "is not NODE.NAME=VALUE" in result.stdout and "Traceback" not in result.stdout
    result, _ = run_system(tmp_path, "--param", "motor.load_mass=1")
    assert "NODE must be one of plant, foc, controller" in result.stdout


def test_a_refused_start_up_value_fails_the_run_with_the_reason(tmp_path):
    result, _ = run_system(tmp_path, "--duration", "0.2", "--param", "controller.target_position=0.9")
    assert result.returncode == 2
    assert "position_controller_node" in result.stdout and "outside the stroke" in result.stdout


def test_right_stamped_commands_from_an_unexpected_node_are_dropped(tmp_path):
    """An impostor answers every /drive/state and /joint_states sample with valid, right-stamped commands."""
    from rclpy.serialization import deserialize_message
    from sc_runtime.cdr import decode_drive_state, decode_joint_state, encode_current_command, encode_pwm

    # Answer samples up to 0.3 s: all arrive while the 3 s run goes on, even from a probe that lags the run by seconds
    # on a loaded machine (seen: 4327 of 5001 answers sent by the end of the run when it answered up to 1 s) [ns].
    last_answered = 300_000_000
    sent = {"/drive/pwm_command": 0, "/drive/current_command": 0}
    with Probe("impostor") as probe:
        pwm_pub = probe.node.create_publisher(PwmCommand, "/drive/pwm_command", LOCKSTEP_QOS)
        command_pub = probe.node.create_publisher(CurrentCommand, "/drive/current_command", LOCKSTEP_QOS)

        def answer_state(data: bytes) -> None:
            stamp = decode_drive_state(data)[0]
            if stamp <= last_answered:
                pwm_pub.publish(deserialize_message(encode_pwm(stamp, 1.0, 0.0, 0.0), PwmCommand))
                sent["/drive/pwm_command"] += 1

        def answer_joints(data: bytes) -> None:
            stamp = decode_joint_state(data)[0]
            if stamp <= last_answered:
                command_pub.publish(deserialize_message(encode_current_command(stamp, 8.0, 0.0), CurrentCommand))
                sent["/drive/current_command"] += 1

        probe.node.create_subscription(DriveState, "/drive/state", answer_state, LOCKSTEP_QOS, raw=True)
        probe.node.create_subscription(JointState, "/joint_states", answer_joints, LOCKSTEP_QOS, raw=True)
        # The plant waits for the impostor's subscriptions too, so that it answers from the first sample.
        result, run = run_system(tmp_path, "--controller", "adaptive", "--case", "load", "--duration", "3.0",
                                 "--listen", "/drive/state", "--listen", "/joint_states")
    assert result.returncode == 0, result.stdout
    assert sent == {"/drive/pwm_command": 1501, "/drive/current_command": 301}
    reports = run["reports"]
    assert reports["plant_node"]["dropped"]["/drive/pwm_command"] == sent["/drive/pwm_command"]
    assert reports["foc_node"]["dropped"]["/drive/current_command"] == sent["/drive/current_command"]
    assert "from a writer that is not foc_node's" in (tmp_path / "logs" / "plant.log").read_text()
    assert "not position_controller_node's" in (tmp_path / "logs" / "foc.log").read_text()
    # Nothing of the impostor's was applied: the run equals the clean reference loop to the last bit.
    ref = run_reference(make_setup("adaptive", "load"), 3.0)
    final = reports["position_controller_node"]["metrics"]["final_slider_position"]
    assert final == pytest.approx(ref["slider_position"][-1], abs=1e-12)
