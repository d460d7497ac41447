"""The paper's claims on the distributed lock-step system, its determinism and its reference loop: the
composed deployment (the paper's six runs, and the cascade law beside them), the processes deployment pinned to one
CPU, and the reference loop give the same bits."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import Probe, run_system
from rclpy.serialization import deserialize_message
from sc_interfaces.msg import ControllerState
from sc_model.timing import seconds
from sc_runtime.messages import from_stamp
from sc_system.reference_loop import make_setup, run_reference
from sensor_msgs.msg import JointState

CASES = ("nominal", "load", "load_disturbance")
DURATION = 3.0


def _recorded_run(out, controller, case, *extra, deployment="composed"):
    """A 3 s lock-step run with a probe recording /joint_states (matched before the first step)."""
    with Probe() as probe:
        probe.record(JointState, "/joint_states")
        probe.record(ControllerState, "/controller/state")
        result, run = run_system(out, "--controller", controller, "--case", case, "--duration", str(DURATION),
                                 "--listen", "/joint_states", "--listen", "/controller/state",
                                 "--deployment", deployment, *extra)
    assert result.returncode == 0, result.stdout
    return probe.messages, run, result.stdout, out


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    """The six paper cases as distributed runs, and the cascade law in the load case: (controller, case) ->
    (messages, run.json, stdout, run dir)."""
    runs = [(c, k) for k in CASES for c in ("robust", "adaptive")] + [("cascade", "load")]
    return {(c, k): _recorded_run(tmp_path_factory.mktemp(f"{c}_{k}"), c, k) for c, k in runs}


def _joints(messages):
    return np.array([[seconds(from_stamp(m.header.stamp)), *m.position, *m.velocity, *m.effort]
                     for m in messages["/joint_states"]])


@pytest.mark.parametrize("case", CASES)
def test_paper_claims_on_the_distributed_system(paper_runs, case):
    errors = {}
    for controller in ("robust", "adaptive"):
        messages, run, stdout, _ = paper_runs[(controller, case)]
        metrics = run["reports"]["position_controller_node"]["metrics"]
        errors[controller] = metrics["final_error"]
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


@pytest.mark.parametrize(("controller", "case"), [(c, k) for k in CASES for c in ("robust", "adaptive")]
                         + [("cascade", "load")])
def test_distributed_run_matches_the_reference_loop(paper_runs, controller, case):
    joints = _joints(paper_runs[(controller, case)][0])
    ref = run_reference(make_setup(controller, case), DURATION)
    np.testing.assert_array_equal(joints[:, 0], ref["time"])
    assert np.max(np.abs(joints[:, 1] - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - ref["slider_position"])) <= 1e-9


def test_the_cascade_law_runs_distributed_and_keeps_the_step_promise(paper_runs):
    """mode cascade (the industrial P-PI with feed-forward, beside the paper's laws), load case: every sample answered
    by it, and the slider within 0.5 mm of the target at 3 s (the reference loop: +0.10 mm)."""
    messages, run, _, _ = paper_runs[("cascade", "load")]
    assert {m.mode for m in messages["/controller/state"]} == {"cascade"}
    metrics = run["reports"]["position_controller_node"]["metrics"]
    assert abs(metrics["final_error"]) < 0.5e-3 and metrics["peak_iq_ref"] < 8.0  # under current_limit: no saturation


def _bag_data(out) -> dict[str, list[bytes]]:
    """The recorded message data of every sim-stamped (hot) topic, per topic in file order."""
    from sc_bag.bag_reader import Bag
    from sc_bag.topics import SIM_STAMPED

    data: dict[str, list[bytes]] = {topic: [] for topic in SIM_STAMPED}
    for message in Bag(out).raw(SIM_STAMPED):
        data[message.topic].append(bytes(message.data))
    return data


def test_composed_and_processes_runs_are_identical_also_pinned_to_one_cpu(paper_runs, tmp_path_factory):
    """The composed run, and a processes run with run_system --pin (chain on one CPU under SCHED_BATCH, recorder on
    the others): the same bits, message by message."""
    first_messages, _, _, first_out = paper_runs[("adaptive", "load_disturbance")]
    second_messages, second_run, _, second_out = _recorded_run(
        tmp_path_factory.mktemp("pinned"), "adaptive", "load_disturbance", "--pin", deployment="processes")
    first, second = _joints(first_messages), _joints(second_messages)
    assert first.shape == second.shape == (3001, 7)
    assert np.array_equal(first, second)  # bit for bit: stamps, positions, velocities, efforts
    first_bag, second_bag = _bag_data(first_out), _bag_data(second_out)
    assert {t: len(m) for t, m in first_bag.items()} == {
        "/drive/state": 15001, "/drive/pwm_command": 15001, "/joint_states": 3001, "/drive/current_command": 3001,
        "/controller/state": 3001, "/clock": 3001}
    assert first_bag == second_bag  # the recorded message data, byte for byte
    # The composed run's exchange is direct inside its process: only what a reader outside it takes (the probe's
    # /joint_states and /controller/state) went through the middleware (/clock neither: the plant sets the sim-time
    # clocks of the nodes beside it), and the probe's copies are the recorder's, decoded alike. The processes run sent
    # every sample through it.
    first_run = paper_runs[("adaptive", "load_disturbance")][1]
    through = {node: r["metrics"]["middleware_publications"] for node, r in first_run["reports"].items()}
    published = {node: r["published"] for node, r in first_run["reports"].items()}
    assert published["plant_node"]["/clock"] == 3001
    assert through == {"plant_node": published["plant_node"]["/joint_states"],
                       "foc_node": 0, "recorder": 0,
                       "position_controller_node": published["position_controller_node"]["/controller/state"]}
    recorded = [deserialize_message(data, JointState) for data in first_bag["/joint_states"]]
    assert np.array_equal(_joints({"/joint_states": recorded}), first)
    for node, report in second_run["reports"].items():
        assert report["metrics"]["middleware_publications"] == sum(report["published"].values()), node
    # Every node ran where --pin put it: the chain on the lowest CPU, the recorder on the rest.
    allowed = sorted(os.sched_getaffinity(0))
    chain = 1 << allowed[0]
    rest = sum(1 << c for c in allowed[1:]) or chain
    masks = {node: report["metrics"]["cpu_affinity_mask"] for node, report in second_run["reports"].items()}
    assert masks == {"plant_node": chain, "foc_node": chain, "position_controller_node": chain, "recorder": rest}
    policies = {node: report["metrics"]["scheduling_policy"] for node, report in second_run["reports"].items()}
    assert policies == {"plant_node": os.SCHED_BATCH, "foc_node": os.SCHED_BATCH,
                        "position_controller_node": os.SCHED_BATCH, "recorder": os.SCHED_OTHER}
    for report in second_run["reports"].values():
        assert report["metrics"]["cpu_time"] > 0.0  # CPU seconds since the first message, every node
    assert second_run["reports"]["foc_node"]["metrics"]["fault"] == 0.0  # its command watchdog never tripped


def test_the_optional_actuation_delay_matches_its_reference_loop(tmp_path):
    """plant.actuation_delay: the duties answering t_k are applied over [t_k+1, t_k+2), in both loops alike."""
    from sc_bag.bag_reader import Bag
    from sc_runtime.cdr import decode_joint_state

    result, run = run_system(tmp_path, "--controller", "adaptive", "--case", "load", "--duration", "1.0",
                             "--param", "plant.actuation_delay=true", "--deployment", "composed")
    assert result.returncode == 0, result.stdout
    joints = np.array([(seconds(stamp), *positions) for stamp, _, positions, _ in
                       (decode_joint_state(m.data) for m in Bag(tmp_path).raw(["/joint_states"]))])
    delayed = run_reference(make_setup("adaptive", "load", plant_overrides={"actuation_delay": True}), 1.0)
    undelayed = run_reference(make_setup("adaptive", "load"), 1.0)
    np.testing.assert_array_equal(joints[:, 0], delayed["time"])
    assert np.max(np.abs(joints[:, 1] - delayed["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - delayed["slider_position"])) <= 1e-9
    assert np.max(np.abs(delayed["crank_angle"] - undelayed["crank_angle"])) > 1e-7  # it is another loop


def test_every_node_publishes_its_diagnostics_with_its_figures(paper_runs):
    """/diagnostics of a lock-step run (robust, nominal; recorded): every node's status, at the start and at the
    end, with what it received and dropped and its own figures (the 1 Hz wall-clock rate and a real-time run's
    figures are make test-realtime's: tests/test_ros_way.py)."""
    from sc_bag.bag_reader import Bag

    statuses: dict[str, list] = {}
    for _, _, array in Bag(paper_runs[("robust", "nominal")][3]).decoded(["/diagnostics"]):
        for status in array.status:
            statuses.setdefault(status.name, []).append({kv.key: kv.value for kv in status.values} |
                                                        {"hardware_id": status.hardware_id})
    assert {"plant_node", "foc_node", "position_controller_node", "recorder"} <= set(statuses), statuses.keys()
    for node, published in statuses.items():
        assert len(published) >= 2, (node, published)  # at the start and once running, at least
        assert published[-1]["state"] in ("running", "finished"), (node, published[-1])
        assert published[-1]["hardware_id"] == "slider_crank_drive"
        if node != "recorder":
            assert any(key.endswith(" received") for key in published[-1]), (node, published[-1])
            assert any(key.endswith(" dropped") for key in published[-1]), (node, published[-1])
    plant = next(status for status in reversed(statuses["plant_node"]) if "step rate [1/s]" in status)
    for key in ("fault", "fault reason", "step rate [1/s]", "peak phase current [A]",
                "lock-step: longest wait for a PWM command [ms]", "/drive/pwm_command received"):
        assert key in plant, plant
    assert plant["fault"] == "0" and float(plant["peak phase current [A]"]) > 1.0
    assert 0 < int(plant["/drive/pwm_command received"]) <= 15001 and plant["/drive/pwm_command dropped"] == "0"
    foc = statuses["foc_node"][-1]
    assert foc["fault"] == "0" and "current bandwidth [Hz]" in foc
    controller = statuses["position_controller_node"][-1]
    assert controller["mode"] == "robust" and "sliding surface S [1/s]" in controller
