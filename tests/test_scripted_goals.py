"""Motions in a whole run: scripted goals (run_system.py --goals) on the distributed system equal the reference
loop with the same goals, and the bag shows each goal; a mode switch while the slider moves gives no step in iq*;
the adaptation does not wind up while the command saturates, nor while the drive is tripped, so a reset recovers
without a second trip."""

from __future__ import annotations

import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from conftest import NEWEST_QOS, ROOT, Probe, run_system, start_run_system, stop, wait_for_steps
from sc_bag.analyze import analyze, load_run
from sc_bag.bag_reader import Bag
from sc_bag.topics import ACTION_FEEDBACK, ACTION_STATUS
from sc_controller.goals import load_goals
from sc_interfaces.msg import ControllerState
from sc_model.protection import FAULT_NONE
from sc_runtime.cdr import decode_drive_fault, decode_joint_state
from sc_system.reference_loop import make_setup, run_reference

EXAMPLE = pathlib.Path(get_package_share_directory("sc_controller")) / "config" / "goals_example.yaml"
PARAM_SET = [sys.executable, str(ROOT / "launch_scripts" / "param_set.py")]
RESET_FAULT = [sys.executable, str(ROOT / "launch_scripts" / "reset_fault.py")]


def _states(out: pathlib.Path) -> dict[str, np.ndarray]:
    """/controller/state of a bag as arrays (time [s] and the fields used here)."""
    fields = ("mode", "target_position", "slider_position", "iq_ref", "iq_ref_unsaturated", "beta_hat",
              "gamma_hat", "current_limit")
    rows = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, *(getattr(m, f) for f in fields))
            for _, _, m in Bag(out).decoded(["/controller/state"])]
    columns = list(zip(*rows, strict=True))
    return {"time": np.array(columns[0]), "mode": list(columns[1]),
            **{f: np.array(c, dtype=float) for f, c in zip(fields[1:], columns[2:], strict=True)}}


def test_a_distributed_run_with_scripted_goals_equals_the_reference_loop_and_its_bag_shows_each_goal(tmp_path):
    out = tmp_path / "run"
    result, run = run_system(out, "--deployment", "processes", "--controller", "robust", "--duration", "4",
                             "--goals", str(EXAMPLE))
    assert result.returncode == 0, result.stdout
    assert "goal 1  point_to_point to 0.4425 m at 0.5 s: succeeded, arrived" in result.stdout, result.stdout
    assert "goal 2  reciprocate to 0.3430 m at 1.5 s: succeeded, arrived" in result.stdout, result.stdout
    # The reference loop with the same goals, the slider held where it starts until the first.
    hold = run["parameters"]["controller"]["target_position"]
    setup = make_setup("robust", "nominal", controller_overrides={"target_position": hold})
    assert abs(hold - 0.3431) < 1e-4  # the initial position, not the paper's step target
    ended = []
    ref = run_reference(setup, 4.0, load_goals(EXAMPLE, setup.nominal), ended)
    joints = [decode_joint_state(m.data) for m in Bag(out).raw(["/joint_states"])]
    assert len(joints) == 4001
    np.testing.assert_array_equal([j[0] * 1e-9 for j in joints], ref["time"])
    assert np.max(np.abs([j[2][0] for j in joints] - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs([j[2][1] for j in joints] - ref["slider_position"])) <= 1e-9
    states = _states(out)
    assert np.max(np.abs(states["target_position"] - ref["desired_position"])) <= 1e-12  # X_d at every sample
    # The goals' results as the reference loop's.
    results = [r for _, r in sorted(ended, key=lambda e: e.key)]
    assert [g["message"] for g in run["goals"]] == [r.message for r in results] == ["arrived", "arrived"]
    for outcome, r in zip(run["goals"], results, strict=True):
        for name in ("final_error", "rms_tracking_error", "max_tracking_error", "peak_current"):
            assert abs(outcome[name] - getattr(r, name)) <= 1e-9, (name, outcome, r)
    assert results[0].rms_tracking_error <= 0.1e-3 and results[1].rms_tracking_error <= 0.2e-3
    # The bag holds the action's feedback (>= 100 Hz of simulated time) and status; rosbags reads them too.
    counts = Bag(out).topic_counts()
    assert counts[ACTION_FEEDBACK] >= (1.0 - 0.5 + 3.5 - 1.5) * 100 and counts[ACTION_STATUS] >= 1
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as reader:
        connections = [c for c in reader.connections if c.topic in (ACTION_FEEDBACK, ACTION_STATUS)]
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]
    progress = [m.feedback.progress for m in decoded if hasattr(m, "feedback")]
    assert len(progress) == counts[ACTION_FEEDBACK] and progress[0] == 0.0 and max(progress) == 1.0
    # sc_bag analyze: each goal from its first to its last sample, its metrics those of the action's result.
    metrics = analyze([str(out)], tmp_path / "analysis")["run"]
    goals = metrics["goals"]
    assert [(g["start"], g["status"]) for g in goals] == [(0.5, "succeeded"), (1.5, "succeeded")]
    assert abs(goals[0]["end"] - 1.0) < 1e-9 and abs(goals[1]["end"] - 3.5) < 1e-9  # each ended as it arrived
    for goal, r in zip(goals, results, strict=True):
        for name in ("final_error", "rms_tracking_error", "max_tracking_error", "peak_current"):
            assert abs(goal[name] - getattr(r, name)) <= 1e-12, (name, goal, r)
    summary = (tmp_path / "analysis" / "summary.md").read_text()
    assert "Goals of run:" in summary and "| 2 (" in summary
    assert (tmp_path / "analysis" / "run.png").stat().st_size > 10_000


def _param_set(name: str, value: str) -> None:
    done = subprocess.run([*PARAM_SET, "/position_controller_node", name, value], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr


class ModeSetter:
    """Sets the controller's mode from the probe's own node, at once: where a param_set.py process takes a second or
    two to start, and a new parameter client as long to be discovered (a fast machine's composed run went 10 s of
    simulated time further meanwhile, its last switch 0.5 s before its end), while the run goes on at several times
    real time. One client, discovered and tried (a get of the mode: both directions of the service matched) before the
    switches need it."""

    def __init__(self, probe) -> None:
        from rclpy.parameter_client import AsyncParameterClient

        self.probe = probe
        self.client = AsyncParameterClient(probe.node, "/position_controller_node")
        assert self.client.wait_for_services(timeout_sec=30.0), "no parameter services of /position_controller_node"
        for _ in range(5):  # (an answer sent before the server matched the client's reader is lost: asked again)
            try:
                answer = probe.call(self.client.get_parameters(["mode"]), timeout=3.0)
                break
            except TimeoutError:
                continue
        else:
            raise AssertionError("no answer from /position_controller_node's get_parameters in five calls")
        assert answer.values[0].string_value == "robust"

    def __call__(self, mode: str) -> None:
        from rclpy.parameter import Parameter

        result = self.probe.call(self.client.set_parameters([Parameter("mode", value=mode)])).results[0]
        assert result.successful, result.reason


def _wait_for_simulated_time(probe, seconds: float, timeout: float = 120.0) -> None:
    """Wait until the run's /controller/state has reached ``seconds`` of simulated time."""
    deadline = time.monotonic() + timeout
    while True:
        with probe.lock:
            states = probe.messages["/controller/state"]
            last = states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9 if states else -1.0
        if last >= seconds:
            return
        assert time.monotonic() < deadline, f"the run did not reach {seconds} s of simulated time (at {last} s)"
        time.sleep(0.05)


SWITCH_RUN = 15.0  # [s] of simulated time: room for three switches a second of simulated time apart


def _simulated_time_of_mode(probe, mode: str, timeout: float = 120.0) -> float:
    """The simulated time [s] of the first /controller/state in ``mode`` (waits for it)."""
    deadline = time.monotonic() + timeout
    while True:
        with probe.lock:
            first = next((m.header.stamp for m in probe.messages["/controller/state"] if m.mode == mode), None)
        if first is not None:
            return first.sec + first.nanosec * 1e-9
        assert time.monotonic() < deadline, f"the controller did not switch to {mode}"
        time.sleep(0.05)


def test_a_mode_switch_while_the_slider_moves_gives_no_step_in_the_current_command(tmp_path):
    """Robust -> cascade -> adaptive -> robust during a reciprocation: the step in iq* at each switch is no larger
    than twice the largest step between the ten samples before it (or a cycle earlier at the same phase, where the
    trajectory itself may step more): what the laws differ by fades out over 0.1 s, or (entering the cascade) its
    integral takes it."""
    goals = tmp_path / "goals.yaml"
    goals.write_text("- {time: 0.2, profile: reciprocate, target_position: 0.40, duration: 1.0}\n")  # until cancelled
    out = tmp_path / "run"
    with Probe("switch_probe") as probe:
        probe.record(ControllerState, "/controller/state", qos=NEWEST_QOS)  # its progress, never behind it
        run = start_run_system(out, "--deployment", "composed", "--controller", "robust",
                               "--duration", str(SWITCH_RUN), "--goals", str(goals))
        try:
            set_mode = ModeSetter(probe)
            _wait_for_simulated_time(probe, 1.5)  # a cycle of the motion behind it, whatever the machine's speed
            for mode in ("cascade", "adaptive"):
                set_mode(mode)
                _wait_for_simulated_time(probe, _simulated_time_of_mode(probe, mode) + 1.0)
            set_mode("robust")
            output = run.communicate(timeout=240)[0]
            assert run.returncode == 0, output
        finally:
            stop(run)
    s = _states(out)
    switches = [k for k in range(1, len(s["mode"])) if s["mode"][k] != s["mode"][k - 1]]
    assert [s["mode"][k] for k in switches] == ["cascade", "adaptive", "robust"]
    # The analysis of the bag shows the switches as such (from /parameter_events and /controller/state).
    analysed = load_run(out)
    assert analysed.mode == "robust"
    assert [mode for _, mode in analysed.mode_changes] == ["cascade", "adaptive", "robust"]
    assert analysed.controller.startswith("robust -> cascade at ")
    steps = np.abs(np.diff(s["iq_ref"]))  # steps[k - 1]: from sample k - 1 to k
    for k in switches:
        assert 1.3 < s["time"][k] < SWITCH_RUN - 1.0  # while the slider moves, a cycle after it started
        # Reference: the largest step among the ten before the switch, or around the same phase a cycle (1000
        # samples) earlier: at a turn of the reciprocation the jerk jumps and iq* steps more by itself.
        before = max(steps[k - 11:k - 1].max(), steps[k - 1006:k - 995].max())
        assert steps[k - 1] <= 2.0 * before, (s["time"][k], steps[k - 1], before)


def test_a_saturating_run_holds_the_estimates_while_the_command_is_at_its_limit(tmp_path):
    """k_gain 3.0 with the load: the command saturates at the start; beta_hat and gamma_hat do not move while it
    does, stay bounded, and the slider settles without a trip."""
    out = tmp_path / "run"
    result, run = run_system(out, "--deployment", "composed", "--controller", "adaptive", "--case", "load",
                             "--duration", "3", "--param", "controller.k_gain=3.0")
    assert result.returncode == 0 and "result                 ok" in result.stdout, result.stdout
    s = _states(out)
    saturated = np.flatnonzero(np.abs(s["iq_ref_unsaturated"]) > s["current_limit"])
    assert len(saturated) > 20 and np.all(np.abs(s["iq_ref"][saturated]) == s["current_limit"][saturated])
    held = saturated[saturated > 0]
    assert np.array_equal(s["beta_hat"][held], s["beta_hat"][held - 1])
    assert np.array_equal(s["gamma_hat"][held], s["gamma_hat"][held - 1])
    assert np.max(np.abs(s["gamma_hat"])) < 1.0 and np.max(np.abs(s["beta_hat"])) < 1.0
    assert abs(run["reports"]["position_controller_node"]["metrics"]["final_error"]) < 0.5e-3
    assert run["reports"]["plant_node"]["metrics"]["fault"] == FAULT_NONE


# A real-time run of 14 s whose trip, reset and settling depend on the machine's scheduling (make test-realtime).
@pytest.mark.realtime_timing
def test_in_real_time_a_trip_then_a_reset_recovers_without_a_second_trip(tmp_path):
    """A controller allowed more than the drive takes trips it at the start; the user lowers current_limit and
    resets the power stage: the estimates held over the trip, so the slider settles and the drive does not trip
    again."""
    out = tmp_path / "run"
    run = start_run_system(out, "--duration", "14", "--mode", "realtime", "--deployment", "composed",
                           "--param", "plant.drive_current_limit=4.0", "--param", "controller.current_limit=20.0",
                           "--param", "controller.drive_current_limit=25.0")
    try:
        wait_for_steps(out, process="composed")
        time.sleep(1.0)  # the trip comes in the first milliseconds
        _param_set("current_limit", "3.0")
        done = subprocess.run([*RESET_FAULT, "/plant_node"], capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr
        output = run.communicate(timeout=240)[0]
        # It says there was a trip (exit 3; on a slow day 4, not real time, with the trip beside it).
        assert run.returncode in (3, 4) and "TRIPPED: plant_node at " in output, output
    finally:
        stop(run)
    # (by the samples' stamps: a real-time recorder may miss samples of /drive/state, best effort, so their index is
    # not their step)
    states = list(Bag(out).raw(["/drive/state"]))
    codes = [decode_drive_fault(m.data)[0] for m in states]
    changes = [codes[k] for k in range(1, len(codes)) if codes[k] != codes[k - 1]]
    assert codes[0] == FAULT_NONE and len(changes) == 2 and changes[-1] == FAULT_NONE  # tripped once, then cleared
    trip, reset = (states[k].log_time * 1e-9 for k in range(1, len(codes)) if codes[k] != codes[k - 1])  # [s]
    s = _states(out)
    tripped = (s["time"] > trip + 5e-3) & (s["time"] < reset)  # 5 ms after the trip: heard
    assert len(set(s["gamma_hat"][tripped])) == 1 and len(set(s["beta_hat"][tripped])) == 1  # held, tripped
    # No wind-up: after the reset the run is the step from rest with the new limit, as a fresh start makes it (the
    # estimates reach what they reach there, not more).
    fresh = run_reference(make_setup("adaptive", "nominal", controller_overrides={"current_limit": 3.0}), 6.0)
    for name in ("gamma_hat", "beta_hat"):
        assert np.max(np.abs(s[name])) <= 1.1 * np.max(np.abs(fresh[name])), name
    assert s["slider_position"].max() <= fresh["slider_position"].max() + 1e-3
    assert s["time"][-1] - reset > 5.0  # time to settle after the reset
    assert abs(s["slider_position"][-1] - s["target_position"][-1]) < 0.5e-3  # recovered: at the target
