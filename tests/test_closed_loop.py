"""The paper's claims on the distributed lock-step system, its determinism and its reference loop."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import Probe, run_system
from sc_controller.reference_loop import make_setup, run_reference
from sc_interfaces.msg import ControllerState
from sc_plant.lockstep import from_stamp
from sc_plant.timing import seconds
from sensor_msgs.msg import JointState

CASES = ("nominal", "load", "load_disturbance")
DURATION = 3.0


def _recorded_run(out, controller, case):
    """A 3 s lock-step run with a probe recording /joint_states (matched before the first step)."""
    with Probe() as probe:
        probe.record(JointState, "/joint_states")
        probe.record(ControllerState, "/controller/state")
        result, run = run_system(out, "--controller", controller, "--case", case, "--duration", str(DURATION),
                                 "--param", "plant.expected_joint_subscribers=3",
                                 "--param", "controller.expected_state_subscribers=2")
    assert result.returncode == 0, result.stdout
    return probe.messages, run, result.stdout


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    """The six paper cases as distributed runs: (controller, case) -> (messages, run.json, stdout)."""
    return {(c, k): _recorded_run(tmp_path_factory.mktemp(f"{c}_{k}"), c, k)
            for k in CASES for c in ("robust", "adaptive")}


def _joints(messages):
    return np.array([[seconds(from_stamp(m.header.stamp)), *m.position, *m.velocity, *m.effort]
                     for m in messages["/joint_states"]])


@pytest.mark.parametrize("case", CASES)
def test_paper_claims_on_the_distributed_system(paper_runs, case):
    errors = {}
    for controller in ("robust", "adaptive"):
        messages, run, stdout = paper_runs[(controller, case)]
        metrics = run["reports"]["position_controller_node"]["metrics"]
        errors[controller] = metrics["final_slider_error"]
        joints = _joints(messages)
        assert len(joints) == 3001  # every position-loop sample of the 3 s run, t = 0 ... 3 s
        assert joints[-1, 2] == pytest.approx(metrics["final_slider_position"], abs=0)
        state = messages["/controller/state"]
        assert state[0].sliding_surface == pytest.approx(-10.48, abs=1e-3)  # S(0)
        assert "final slider position" in stdout and "real-time factor" in stdout
    assert abs(errors["adaptive"]) < 0.5e-3  # the adaptive controller ends within 0.5 mm of the target
    if case != "nominal":
        assert abs(errors["robust"]) > abs(errors["adaptive"])  # the model mismatch leaves the robust one off
        assert abs(errors["robust"]) > 1e-3


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("controller", ["robust", "adaptive"])
def test_distributed_run_matches_the_reference_loop(paper_runs, controller, case):
    joints = _joints(paper_runs[(controller, case)][0])
    ref = run_reference(make_setup(controller, case), DURATION)
    np.testing.assert_array_equal(joints[:, 0], ref["time"])
    assert np.max(np.abs(joints[:, 1] - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - ref["slider_position"])) <= 1e-9


def test_two_lockstep_runs_are_identical(paper_runs, tmp_path):
    first = _joints(paper_runs[("adaptive", "load_disturbance")][0])
    second = _joints(_recorded_run(tmp_path, "adaptive", "load_disturbance")[0])
    assert first.shape == second.shape == (3001, 7)
    assert np.array_equal(first, second)  # bit for bit: stamps, positions, velocities, efforts


def test_the_optional_actuation_delay_matches_its_reference_loop(tmp_path):
    """plant.actuation_delay: the duties answering t_k are applied over [t_k+1, t_k+2), in both loops alike."""
    from sc_bag.bag_reader import Bag
    from sc_plant.cdr import decode_joint_state

    result, run = run_system(tmp_path, "--controller", "adaptive", "--case", "load", "--duration", "1.0",
                             "--param", "plant.actuation_delay=true")
    assert result.returncode == 0, result.stdout
    joints = np.array([(seconds(stamp), *positions) for stamp, _, positions, _ in
                       (decode_joint_state(m.data) for m in Bag(tmp_path).raw(["/joint_states"]))])
    delayed = run_reference(make_setup("adaptive", "load", plant_overrides={"actuation_delay": True}), 1.0)
    undelayed = run_reference(make_setup("adaptive", "load"), 1.0)
    np.testing.assert_array_equal(joints[:, 0], delayed["time"])
    assert np.max(np.abs(joints[:, 1] - delayed["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - delayed["slider_position"])) <= 1e-9
    assert np.max(np.abs(delayed["crank_angle"] - undelayed["crank_angle"])) > 1e-7  # it is another loop
