"""The managed drive: plant_node and foc_node as lifecycle nodes, driven with launch_scripts/lifecycle.py (the
stand-in for `ros2 lifecycle set`) as a user would, in lock-step.

Inactive, the plant holds (lock-step) and the FOC answers with zero voltage; a pause of the plant changes no
value of the run; cleanup and a new activation start a second run from t = 0, equal to the first. Hostile
requests (transitions by id that the state does not offer, unknown ids, a reset in every state) are refused or
answered, and the nodes go on serving: the run that follows is the reference run."""

from __future__ import annotations

import math
import pathlib
import subprocess
import sys
import time

import numpy as np
from conftest import Probe
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from sc_interfaces.msg import PwmCommand
from sc_runtime.messages import from_stamp
from sc_system.reference_loop import make_setup, run_reference
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from test_by_hand import _command, _stop_all

LIFECYCLE = pathlib.Path(__file__).resolve().parents[1] / "launch_scripts" / "lifecycle.py"
MANUAL = ["-p", "autostart:=false"]


def lifecycle(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(LIFECYCLE), *args], capture_output=True, text=True, timeout=60)


def _joints(probe: Probe) -> np.ndarray:
    return np.array([[from_stamp(m.header.stamp), *m.position] for m in list(probe.messages["/joint_states"])])


def _wait_for(predicate, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


# Transitions by id alone (no label, as a lifecycle manager other than ros2cli may send them) that an
# unconfigured node does not offer, and ids that are no transition at all: each refused.
UNAVAILABLE_TRANSITIONS = (Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_DEACTIVATE,
                           Transition.TRANSITION_CLEANUP, Transition.TRANSITION_ACTIVE_SHUTDOWN,
                           Transition.TRANSITION_ON_CONFIGURE_SUCCESS, Transition.TRANSITION_DESTROY, 99, 255)


def _call(probe: Probe, srv_type, name: str, request):
    """The answer of the service ``name`` to ``request`` (asked again if a first answer is lost in discovery)."""
    client = probe.node.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=30.0), name
    for _ in range(3):
        try:
            return probe.call(client.call_async(request), timeout=5.0)
        except TimeoutError:
            continue
    raise AssertionError(f"{name} did not answer")


def _state(probe: Probe, node: str) -> str:
    return _call(probe, GetState, f"{node}/get_state", GetState.Request()).current_state.label


def _hostile_requests(probe: Probe, procs: list[subprocess.Popen], states: dict[str, str]) -> None:
    """In each node's state: every unavailable transition by id refused (unconfigured), a reset answered, the
    nodes alive and serving, in the same state."""
    for node, state in states.items():
        if state == "unconfigured":
            for transition in UNAVAILABLE_TRANSITIONS:
                answer = _call(probe, ChangeState, f"{node}/change_state",
                               ChangeState.Request(transition=Transition(id=transition)))
                assert not answer.success, (node, transition)
        reset = _call(probe, Trigger, f"{node}/reset_fault", Trigger.Request())
        assert reset.message, (node, state)  # answered, with what it did
        assert _state(probe, node) == state, (node, state)
    assert all(proc.poll() is None for proc in procs), [proc.returncode for proc in procs]


def test_the_drive_driven_through_its_life_cycle_by_hand():
    procs: list[subprocess.Popen] = []
    with Probe("lifecycle_probe") as probe:
        probe.record(JointState, "/joint_states")
        probe.record(PwmCommand, "/drive/pwm_command")
        try:
            procs.append(subprocess.Popen(_command("foc") + MANUAL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          text=True))
            procs.append(subprocess.Popen(_command("controller"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          text=True))
            plant = subprocess.Popen(_command("plant") + MANUAL + ["-p", "duration:=0.0"], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
            procs.append(plant)
            _hostile_requests(probe, procs, {"/plant_node": "unconfigured", "/foc_node": "unconfigured"})
            # What the states offer, and one line (exit 2) for a transition they do not.
            assert lifecycle("get", "/plant_node").stdout == "/plant_node: unconfigured\n"
            refused = lifecycle("set", "/plant_node", "activate")
            assert refused.returncode == 2, refused
            assert refused.stderr == ("lifecycle: /plant_node: activate is not a transition of state unconfigured "
                                      "(it offers configure, shutdown)\n")
            missing = lifecycle("set", "/no_such_node", "configure")
            assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "/no_such_node" in missing.stderr
            for node, transition, state in (("/foc_node", "configure", "inactive"),
                                            ("/plant_node", "configure", "inactive"),
                                            ("/foc_node", "activate", "active")):
                done = lifecycle("set", node, transition)
                assert (done.returncode, done.stdout) == (0, f"{node}: {state}\n"), done
            _hostile_requests(probe, procs, {"/plant_node": "inactive", "/foc_node": "active"})
            time.sleep(1.0)
            assert not probe.messages["/joint_states"]  # configured but inactive: the run has not begun
            assert lifecycle("set", "/plant_node", "activate").returncode == 0  # the power stage: the run begins
            _wait_for(lambda: len(probe.messages["/joint_states"]) > 200)
            _hostile_requests(probe, procs, {"/plant_node": "active", "/foc_node": "active"})  # while it runs
            # Deactivated, the lock-step plant holds: no sample, the simulated time stands.
            assert lifecycle("set", "/plant_node", "deactivate").stdout == "/plant_node: inactive\n"
            held = len(probe.messages["/joint_states"])
            time.sleep(1.0)
            assert len(probe.messages["/joint_states"]) == held
            assert lifecycle("set", "/plant_node", "activate").returncode == 0
            _wait_for(lambda: len(probe.messages["/joint_states"]) > held + 200)
            # The FOC deactivated: zero voltage (every phase at mid-bus) while the plant runs on.
            assert lifecycle("set", "/foc_node", "deactivate").stdout == "/foc_node: inactive\n"
            sent = len(probe.messages["/drive/pwm_command"])
            _wait_for(lambda: len(probe.messages["/drive/pwm_command"]) > sent + 500)
            after = list(probe.messages["/drive/pwm_command"])[sent + 10:]  # (the ones in flight at the switch)
            assert after and all((m.duty_a, m.duty_b, m.duty_c) == (0.5, 0.5, 0.5) for m in after)
            assert lifecycle("set", "/plant_node", "deactivate").returncode == 0
            # The samples up to the FOC's deactivation, the pause among them, are the reference run's: the pause
            # changed nothing.
            n = held + 150
            first = _joints(probe)[:n]
            seconds = float(math.ceil(n / 1000))  # a reference run long enough (1 kHz position samples)
            ref = {k: v[:n] for k, v in run_reference(make_setup("adaptive", "nominal"), seconds).items()
                   if k in ("time", "crank_angle", "slider_position")}
            assert len(first) == n
            np.testing.assert_array_equal(first[:, 0] * 1e-9, ref["time"])
            assert np.array_equal(first[:, 1], ref["crank_angle"]) and np.array_equal(first[:, 2],
                                                                                      ref["slider_position"])
            # cleanup, configure, activate: a second run from t = 0 (the FOC active again), equal to the first.
            probe.messages["/joint_states"].clear()
            for node, transition in (("/plant_node", "cleanup"), ("/plant_node", "configure"),
                                     ("/foc_node", "activate"), ("/plant_node", "activate")):
                assert lifecycle("set", node, transition).returncode == 0, (node, transition)
            _wait_for(lambda: len(probe.messages["/joint_states"]) > n)
            second = _joints(probe)[:n]
            np.testing.assert_array_equal(second[:, 0] * 1e-9, ref["time"])
            assert np.array_equal(second[:, 1], ref["crank_angle"]) and np.array_equal(second[:, 2],
                                                                                      ref["slider_position"])
            # shutdown ends the plant's run: its process exits 0.
            assert lifecycle("set", "/plant_node", "shutdown").stdout == "/plant_node: finalized\n"
            plant.wait(timeout=30)
            assert plant.returncode == 0
        finally:
            outputs = _stop_all(procs)
    assert all(p.returncode == 0 for p in procs), outputs
