"""The three nodes started by hand, as the README's `ros2 run` lines start them (their installed parameter
files), in any order: a lock-step run equal to run_system's (the reference loop's) bit for bit."""

from __future__ import annotations

import pathlib
import signal
import subprocess
import time

import numpy as np
import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from conftest import Probe
from sc_runtime.messages import from_stamp
from sc_system.reference_loop import make_setup, run_reference
from sensor_msgs.msg import JointState

DURATION = 1.0
NODES = {"plant": ("sc_plant", "plant_node", "plant.yaml"), "foc": ("sc_controller", "foc_node", "controller.yaml"),
         "controller": ("sc_controller", "position_controller_node", "controller.yaml")}
EXTRA = {"plant": ["-p", f"duration:={DURATION}", "-p", "expected_joint_subscribers:=2"]}  # + the probe here


def _stop_all(procs: list[subprocess.Popen]) -> list[str]:
    """SIGINT each process still running; its output (SIGKILL and a note after 30 s without an exit)."""
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    outputs = []
    for proc in procs:
        try:
            outputs.append(proc.communicate(timeout=30)[0])
        except subprocess.TimeoutExpired:
            proc.kill()
            outputs.append(proc.communicate()[0] + "\n[did not exit within 30 s of SIGINT: killed]")
    return outputs


def _exits(proc: subprocess.Popen, timeout: float) -> bool:
    """Whether ``proc`` exits within ``timeout`` [s] (else it is stopped with the others, its output asserted on)."""
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        return False
    return True


def _command(short: str) -> list[str]:
    """What `ros2 run PKG EXE --ros-args --params-file $(ros2 pkg prefix PKG)/share/PKG/config/FILE` runs."""
    package, executable, config = NODES[short]
    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    params = pathlib.Path(get_package_share_directory(package)) / "config" / config
    return [str(path), "--ros-args", "--params-file", str(params), *EXTRA.get(short, [])]


@pytest.mark.parametrize("order", [("plant", "foc", "controller"), ("controller", "foc", "plant"),
                                   ("foc", "plant", "controller")], ids="-".join)
def test_three_nodes_started_by_hand_in_any_order_make_the_reference_run(order):
    procs: dict[str, subprocess.Popen] = {}
    with Probe("by_hand_probe") as probe:
        probe.record(JointState, "/joint_states")
        try:
            for short in order:
                procs[short] = subprocess.Popen(_command(short), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                text=True)
                time.sleep(1.0)  # one after the other, as a user would start them
            ended = _exits(procs["plant"], 120)  # the plant ends its run after DURATION and exits
            deadline = time.monotonic() + 10
            while len(probe.messages["/joint_states"]) < 1001 and time.monotonic() < deadline:
                time.sleep(0.05)
        finally:
            outputs = dict(zip(procs, _stop_all(list(procs.values())), strict=True))
    assert ended and all(proc.returncode == 0 for proc in procs.values()), outputs
    joints = np.array([[from_stamp(m.header.stamp) * 1e-9, *m.position] for m in probe.messages["/joint_states"]])
    ref = run_reference(make_setup("adaptive", "nominal"), DURATION)
    np.testing.assert_array_equal(joints[:, 0], ref["time"])  # every sample, t = 0 ... 1 s
    assert np.array_equal(joints[:, 1], ref["crank_angle"]) and np.array_equal(joints[:, 2], ref["slider_position"])


def test_a_restarted_plant_starts_a_second_run_equal_to_the_first():
    """FOC and controller stay up; the plant runs, exits and is started again: the second run starts cleanly
    (the FOC's history of the first run's duties is refused as an earlier run's, never applied) and equals the
    first, both the reference loop's."""
    procs: dict[str, subprocess.Popen] = {}
    plants: list[subprocess.Popen] = []
    hung = 0  # the run whose plant did not exit within 120 s
    with Probe("restart_probe") as probe:
        probe.record(JointState, "/joint_states")
        try:
            for short in ("foc", "controller"):
                procs[short] = subprocess.Popen(_command(short), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                                text=True)
            for run in (1, 2):
                plants.append(subprocess.Popen(_command("plant"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                               text=True))
                if not _exits(plants[-1], 120):
                    hung = run  # (asserted below, with every process's output)
                    break
                deadline = time.monotonic() + 10
                while len(probe.messages["/joint_states"]) < 1001 * run and time.monotonic() < deadline:
                    time.sleep(0.05)
        finally:
            outputs = dict(zip(procs, _stop_all(list(procs.values())), strict=True))
            plant_outputs = _stop_all(plants)
    assert not hung and [p.returncode for p in plants] == [0, 0], \
        f"run {hung} did not end:\n" * bool(hung) + "\n".join(plant_outputs) + "\n" + "\n".join(outputs.values())
    assert all(proc.returncode == 0 for proc in procs.values()), outputs
    joints = np.array([[from_stamp(m.header.stamp) * 1e-9, *m.position] for m in probe.messages["/joint_states"]])
    assert len(joints) == 2002, len(joints)
    first, second = joints[:1001], joints[1001:]
    assert np.array_equal(first, second)  # bit for bit
    ref = run_reference(make_setup("adaptive", "nominal"), DURATION)
    np.testing.assert_array_equal(second[:, 0], ref["time"])
    assert np.array_equal(second[:, 1], ref["crank_angle"]) and np.array_equal(second[:, 2], ref["slider_position"])
