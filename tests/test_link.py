"""The controller's link as a block of the loop (sc_model.link) on the distributed system: a late, lossy link with an
outage gives the same bits in the processes, drive and composed deployments, equal to the reference loop and the
batch engine within 1e-9 rad; what it loses is what its draws say; the latency-aware law distributed; a real-time run
and its lock-step twin; bad link values are refused before anything starts. (An outage longer than the watchdog:
tests/test_events.py, the shipped trip example.)"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import call_main, run_system
from sc_model.kernel import pack
from sc_model.link import COMMAND, LinkParams, command_due, draw, link_config, outage_table, sample_lost
from sc_model.timing import seconds
from sc_system.reference_loop import make_setup, run_reference

DURATION = 1.5
LINK = {"latency": 0.003, "command_loss": 0.05, "sample_loss": 0.02, "jitter": 0.0005, "outage_starts": (1.0,),
        "outage_ends": (1.03,)}
DEPLOYMENTS = ("composed", "drive", "processes")


def _link_args(link: dict) -> list[str]:
    args = []
    for name, value in link.items():
        args += ["--param", f"link.{name}={list(value) if isinstance(value, tuple) else value}"]
    return args


@pytest.fixture(scope="module")
def link_runs(tmp_path_factory):
    """The adaptive law, the load case, 1.5 s over the link LINK, in each deployment: deployment -> (result, run.json,
    run dir)."""
    runs = {}
    for deployment in DEPLOYMENTS:
        out = tmp_path_factory.mktemp(deployment)
        result, run = run_system(out, "--controller", "adaptive", "--case", "load", "--duration", str(DURATION),
                                 "--deployment", deployment, *_link_args(LINK))
        assert result.returncode == 0, result.stdout
        runs[deployment] = (result, run, out)
    return runs


def _bag(out) -> dict[str, list[bytes]]:
    from sc_bag.bag_reader import Bag
    from sc_bag.topics import SIM_STAMPED

    data: dict[str, list[bytes]] = {topic: [] for topic in SIM_STAMPED}
    for message in Bag(out).raw(SIM_STAMPED):
        data[message.topic].append(bytes(message.data))
    return data


def _stamps(messages: list[bytes], decode) -> list[int]:
    return [decode(data)[0] for data in messages]


def test_a_late_lossy_link_gives_the_same_bits_in_every_deployment(link_runs):
    bags = {deployment: _bag(out) for deployment, (_, _, out) in link_runs.items()}
    assert len(bags["composed"]["/joint_states"]) == 1501
    for deployment in ("drive", "processes"):
        assert bags[deployment] == bags["composed"], deployment  # every recorded message, byte for byte
    # In the drive deployment only what crosses to the controller's process (/clock too, which its sim-time clock
    # reads) went through the middleware: the PWM duties and the drive's samples stayed inside the drive.
    reports = link_runs["drive"][1]["reports"]
    through = {node: r["metrics"]["middleware_publications"] for node, r in reports.items()}
    plant = reports["plant_node"]["published"]
    assert through == {"plant_node": plant["/joint_states"] + plant["/clock"], "foc_node": 0, "recorder": 0,
                       "position_controller_node": sum(reports["position_controller_node"]["published"].values())}


def test_the_distributed_run_over_the_link_equals_the_reference_loop_and_the_batch_engine(link_runs):
    from sc_runtime.cdr import decode_joint_state
    from sc_study.batch import simulate

    joints = np.array([(seconds(stamp), *positions) for stamp, _, positions, _ in
                       (decode_joint_state(data) for data in _bag(link_runs["composed"][2])["/joint_states"])])
    setup = make_setup("adaptive", "load", link_overrides=LINK)
    ref = run_reference(setup, DURATION)
    batch = simulate([setup], DURATION)[0]
    np.testing.assert_array_equal(joints[:, 0], ref["time"])
    assert np.max(np.abs(joints[:, 1] - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - ref["slider_position"])) <= 1e-9
    assert np.max(np.abs(batch[:, 0] - ref["crank_angle"])) <= 1e-9
    ideal = run_reference(make_setup("adaptive", "load"), DURATION)
    assert np.max(np.abs(ideal["crank_angle"] - ref["crank_angle"])) > 1e-6  # the link is another loop
    metrics = link_runs["composed"][1]["reports"]["position_controller_node"]["metrics"]
    assert metrics["final_slider_position"] == joints[-1, 2]


def test_what_the_link_loses_is_what_its_draws_say(link_runs):
    from sc_runtime.cdr import decode_current_command, decode_joint_state

    _, run, out = link_runs["drive"]
    bag = _bag(out)
    config = pack(link_config(LinkParams(**LINK), 0.05, 2000.0))
    outages = outage_table(LinkParams(**LINK))
    samples = _stamps(bag["/joint_states"], decode_joint_state)
    kept = [s for s in samples if not sample_lost(s, config, outages)]
    answered = _stamps(bag["/drive/current_command"], decode_current_command)
    assert answered == kept  # a lost sample gets no answer; every other one does
    assert len(bag["/controller/state"]) == len(kept)
    lost_in_outage = [s for s in samples if 1.0 <= seconds(s) < 1.03]
    assert len(lost_in_outage) == 30 and not set(lost_in_outage) & set(answered)
    lost_samples = len(samples) - len(kept)
    assert 30 + 0.01 * len(samples) < lost_samples < 30 + 0.04 * len(samples)  # the outage and ~2 %
    reports = run["reports"]
    assert reports["position_controller_node"]["metrics"]["link_lost_samples"] == lost_samples
    lost_commands = [s for s in kept if draw(1, COMMAND, s) < 0.05 or 1.0 <= seconds(command_due(s, config)) < 1.03]
    assert reports["foc_node"]["metrics"]["link_lost_commands"] == len(lost_commands) > 0
    assert reports["foc_node"]["metrics"]["fault"] == 0.0  # 30 ms: below the 50 ms watchdog
    assert f"link losses            {lost_samples} joint samples, {len(lost_commands)} current commands" in \
        link_runs["drive"][0].stdout


def test_the_latency_aware_law_runs_distributed_as_in_the_reference_loop(tmp_path):
    """controller.latency_compensation over a 40 ms link with the fast gains (the paper's law is lost there): the
    composed deployment equals the reference loop within 1e-9 rad (every deployment gives the same bits: the fixture's
    test), and it holds the step."""
    controller = {"lambda_e": 30.0, "k_gain": 5.0, "latency_compensation": True}
    result, run = run_system(tmp_path, "--controller", "robust", "--case", "load", "--duration", "1.5",
                             "--deployment", "composed", "--param", "link.latency=0.04",
                             *(arg for name, value in controller.items()
                               for arg in ("--param", f"controller.{name}={str(value).lower()}")))
    assert result.returncode == 0, result.stdout
    from sc_runtime.cdr import decode_joint_state

    angles = np.array([decode_joint_state(data)[2][0] for data in _bag(tmp_path)["/joint_states"]])
    ref = run_reference(make_setup("robust", "load", controller_overrides=controller,
                                   link_overrides={"latency": 0.04}), 1.5)
    assert np.max(np.abs(angles - ref["crank_angle"])) <= 1e-9
    assert abs(run["reports"]["position_controller_node"]["metrics"]["final_error"]) < 0.5e-3


def test_a_real_time_run_over_the_link_is_told_how_far_it_ends_from_its_lock_step_twin(tmp_path, link_runs):
    """--mode realtime with link.latency=0.005: the summary and run.json carry its lock-step twin's end (the reference
    loop of the same parameters) and how far apart the two end (no timing asserted); a lock-step run has none."""
    result, run = run_system(tmp_path, "--mode", "realtime", "--deployment", "drive", "--duration", "1.0",
                             "--param", "link.latency=0.005", "--keep-going")
    assert result.returncode in (0, 4), result.stdout  # (4: the machine did not hold real time, and said so)
    twin = run["lockstep_twin"]
    ref = run_reference(make_setup("adaptive", "nominal", link_overrides={"latency": 0.005}), 1.0)
    assert twin["final_slider_position"] == float(ref["slider_position"][-1])
    final = run["reports"]["position_controller_node"]["metrics"]["final_slider_position"]
    assert (f"lock-step twin         ends at {twin['final_slider_position']:.5f} m" in result.stdout
            and f"this run ends {(final - twin['final_slider_position']) * 1e3:+.3f} mm from it" in result.stdout)
    assert link_runs["composed"][1]["lockstep_twin"] == {}


@pytest.mark.parametrize(("args", "reason"), [
    (["link.latency=-0.001"], "latency must be >= 0, got -0.001"),
    (["link.sample_loss=1.5"], "sample_loss must be <= 1, got 1.5"),
    (["link.command_loss=nan"], "command_loss must be finite, got nan"),
    (["link.jitter=.inf"], "jitter must be finite, got inf"),
    (["link.outage_starts=[2.5]"], "link.outage_starts and link.outage_ends must have the same length, got 1 and 0"),
    (["link.outage_starts=[2.5]", "link.outage_ends=[2.4]"], "outage 1 ends at 2.4 s, not after it starts (2.5 s)"),
    (["link.outage_starts=[.nan]", "link.outage_ends=[2.4]"], "outage_starts element must be finite"),
    (["link.delay=0.1"], "link has no parameter 'delay'"),
    (["controller.link.latency=0.1"], "link.latency must be the same on foc_node and position_controller_node"),
])
def test_a_bad_link_gives_one_line_and_exit_code_2_before_anything_starts(tmp_path, args, reason):
    out = tmp_path / "run"
    argv = ["--out", str(out)]
    for arg in args:
        argv += ["--param", arg]
    result = call_main("sc_launch.cli", argv)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("run_system: ") and reason in lines[0], lines
    assert result.stdout == "" and not out.exists()
