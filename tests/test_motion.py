"""Motion commands on the distributed system: MoveSlider goals sent to position_controller_node's ~/move_slider with
launch_scripts/move_slider.py (the stand-in for `ros2 action send_goal`), as a user would, during a lock-step run.

A 0.1 m minimum-jerk move in 0.5 s and a 1 Hz reciprocation over the same stroke track within a tenth of a
millimetre and a fifth of one, drawing far less current than the paper's step; bad goals are refused with the
reason (a table of malformed ones from a plain action client: each aborted, the slider holding, the node serving
on); a cancel decelerates and holds; a new goal preempts the running one."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import threading
import time

import pytest
from conftest import ROOT, start_run_system, stop

MOVE_SLIDER = ROOT / "launch_scripts" / "move_slider.py"
RESULT = re.compile(r"result: (?P<message>.*); final error (?P<final>\S+) mm, tracking RMS (?P<rms>\S+) mm, "
                    r"max (?P<max>\S+) mm, peak \|iq\*\| (?P<peak>\S+) A")


def move(*args: str) -> tuple[int, dict[str, str], str]:
    """Run move_slider.py to its end: (exit code, the result's fields, its output)."""
    done = subprocess.run([sys.executable, str(MOVE_SLIDER), *args, "--quiet", "--wait", "30"], capture_output=True,
                          text=True, timeout=120)
    found = RESULT.search(done.stdout)
    return done.returncode, (found.groupdict() if found else {}), done.stdout + done.stderr


def send(*args: str) -> subprocess.Popen:
    """Start move_slider.py and return once the server has accepted its goal (a goal in flight when the next
    command runs would make the order of two goals a race on a loaded machine)."""
    client = subprocess.Popen([sys.executable, str(MOVE_SLIDER), *args, "--quiet", "--wait", "30"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []

    def read_to_acceptance() -> None:
        for line in client.stdout:
            lines.append(line)
            if line.startswith("goal accepted"):
                return

    reader = threading.Thread(target=read_to_acceptance, daemon=True)
    reader.start()
    reader.join(timeout=60.0)
    if not (lines and lines[-1].startswith("goal accepted")):
        client.kill()
        raise AssertionError(f"move_slider.py {' '.join(args)}: no goal accepted in 60 s: {''.join(lines)}")
    return client


def test_moves_reciprocations_refusals_cancel_and_preemption(tmp_path):
    run = start_run_system(tmp_path, "--deployment", "composed", "--controller", "robust", "--duration", "120",
                           "--param", "controller.target_position=0.3431")  # held at the start until a goal
    clients: list[subprocess.Popen] = []
    try:
        # The paper's stroke as a minimum-jerk move: 0.343 -> 0.4425 m in 0.5 s.
        code, result, output = move("0.4425", "--duration", "0.5", "--start-time", "3.0")
        assert code == 0 and result["message"] == "arrived", output
        assert float(result["rms"]) <= 0.1 and abs(float(result["final"])) <= 0.5, output
        assert float(result["peak"]) < 0.6 * 5.4, output  # the step asks 5.4 A for the same stroke
        # Back and forth over it at 1 Hz, 4 cycles.
        code, result, output = move("0.343", "--profile", "reciprocate", "--duration", "1.0", "--cycles", "4")
        assert code == 0 and result["message"] == "arrived" and float(result["rms"]) <= 0.2, output
        # Refused, with the reason (the goal aborts at once; the slider stays where it is).
        for args, reason in ((["0.6"], "outside the stroke"), (["0.40", "--duration", "-1"], "duration must be >= 0"),
                             (["0.40", "--profile", "reciprocate"], "needs a period"),
                             (["0.343", "--duration", "0.02"], "predicts a peak current")):
            code, result, output = move(*args)
            assert code == 1 and result["message"].startswith("refused: ") and reason in result["message"], output
        # Until cancelled: Ctrl-C of the client decelerates the slider and holds it.
        endless = send("0.40", "--profile", "reciprocate", "--duration", "1.0")
        clients.append(endless)
        time.sleep(2.0)
        endless.send_signal(signal.SIGINT)
        output = endless.communicate(timeout=60)[0]
        assert endless.returncode == 0 and "result: cancelled: held at " in output, output
        # A new goal preempts the running one.
        slow = send("0.43", "--duration", "20")
        clients.append(slow)
        time.sleep(1.0)
        code, result, output = move("0.39", "--duration", "0.5")
        assert code == 0 and result["message"] == "arrived", output
        slow_output = slow.communicate(timeout=60)[0]
        assert slow.returncode == 1 and "result: preempted" in slow_output, slow_output
    finally:
        stop(*clients, run)


NAN, INF = math.nan, math.inf
# Malformed MoveSlider goals, as a client other than move_slider.py may send them (it stops most before sending),
# one of each kind (sc_controller's test_controller_goals.py has them all): the goal's fields, what the refusal must
# name. MoveSlider.Goal() as it comes is the first: target 0 m, off the stroke.
HOSTILE_GOALS = (
    ({}, "slider position 0.0 m is outside the stroke"),
    ({"target_position": 0.6}, "slider position 0.6 m is outside the stroke"),
    ({"target_position": NAN}, "target_position must be finite, got nan"),
    ({"target_position": 0.40, "profile": "spiral"}, "unknown profile 'spiral'"),
    ({"target_position": 0.40, "duration": -1.0}, "duration must be >= 0, got -1.0"),
    ({"target_position": 0.40, "duration": INF}, "duration must be finite, got inf"),
    ({"target_position": 0.40, "duration": 1e-200}, "duration must be 0 (a step) or at least 1 ms"),  # ended the node
    ({"target_position": 0.40, "duration": 1e300}, "after the latest a ROS time stamp carries"),
    ({"target_position": 0.40, "profile": "reciprocate"}, "a reciprocation needs a period (duration > 0)"),
    ({"target_position": 0.40, "profile": "reciprocate", "duration": 1e-200}, "at least 1 ms"),  # "arrived" at once
    ({"target_position": 0.40, "profile": "reciprocate", "duration": 1.0, "cycles": 2**32 - 1}, "after the latest"),
    ({"target_position": 0.40, "duration": 1.0, "tolerance": NAN}, "tolerance must be finite, got nan"),  # accepted
    ({"target_position": 0.40, "start_time": -INF}, "start_time must be finite, got -inf"),
)


def test_a_plain_rclpy_action_client_gets_refusals_with_their_reasons_and_feedback_at_100_hz(tmp_path):
    """Goals from another process's plain ActionClient: malformed ones (HOSTILE_GOALS, values the command-line
    client would stop before sending among them) are each aborted at once by the server with a "refused: " naming
    what is wrong, the slider holding where it was and the node serving on; a move's feedback comes every 10 ms of
    simulated time."""
    from action_msgs.msg import GoalStatus
    from conftest import Probe
    from rclpy.action import ActionClient
    from rclpy.qos import QoSProfile
    from rclpy.serialization import deserialize_message
    from sc_interfaces.action import MoveSlider
    from sc_runtime.qos import loop_qos
    from sensor_msgs.msg import JointState

    run = start_run_system(tmp_path, "--deployment", "composed", "--controller", "robust", "--duration", "120",
                           "--param", "controller.target_position=0.3431")
    try:
        with Probe("motion_probe") as probe:
            joints: list[bytes] = []  # every sample, undecoded (not probe.record: a 120 s run would never drain)
            probe.node.create_subscription(JointState, "/joint_states", joints.append, loop_qos(True), raw=True)
            client = ActionClient(probe.node, MoveSlider, "/position_controller_node/move_slider",  # (a second of
                                  feedback_sub_qos_profile=QoSProfile(depth=100))  # feedback kept, as the server)
            assert client.wait_for_server(timeout_sec=60.0)
            # The server's side of the discovery may lag this side's on a loaded machine: Fast DDS drops a response
            # to a client whose reader it has not matched yet ("failed to send response (timeout)").
            time.sleep(1.0)

            def send_all(goals: list[dict], together: int = 8) -> list:
                """(status, result) of each goal, ``together`` of them in flight at a time (the action's services
                keep ten requests waiting)."""
                answers = []
                for k in range(0, len(goals), together):
                    handles = [probe.call(future) for future in [client.send_goal_async(MoveSlider.Goal(**fields))
                                                                 for fields in goals[k:k + together]]]
                    assert all(handle.accepted for handle in handles)
                    answers += [probe.call(future, timeout=60.0) for future in [h.get_result_async() for h in handles]]
                return [(answer.status, answer.result) for answer in answers]

            # A negative cycle count cannot be on the wire (uint32): the message type refuses it, nothing is sent.
            with pytest.raises(AssertionError):
                MoveSlider.Goal(cycles=-1, check_fields=True)
            while len(joints) < 100:  # the run is on: the slider holds at 0.3431 m
                time.sleep(0.05)
            before = len(joints)
            answers = send_all([fields for fields, _ in HOSTILE_GOALS])
            for (fields, reason), (status, result) in zip(HOSTILE_GOALS, answers, strict=True):
                assert status == GoalStatus.STATUS_ABORTED, (fields, status, result.message[:200])
                assert result.message.startswith("refused: ") and reason in result.message, (fields,
                                                                                             result.message[:200])
            assert run.poll() is None, run.communicate()[0]
            # Nothing moved: the slider held where it was, every sample of the table's time (and after it).
            while len(joints) < before + 200:
                time.sleep(0.05)
            held = [deserialize_message(data, JointState).position[1] for data in joints[before - 50:]]
            assert max(abs(x - 0.3431) for x in held) < 1e-4, max(abs(x - 0.3431) for x in held)
            stamps = []
            handle = probe.call(client.send_goal_async(
                MoveSlider.Goal(target_position=0.40, duration=0.5),
                feedback_callback=lambda m: stamps.append(m.feedback.stamp.sec + m.feedback.stamp.nanosec * 1e-9)))
            assert handle.accepted
            # The result only once the feedback is in: the result and the feedback travel apart, and rclpy's client
            # forgets a goal's feedback callback when its result comes (what comes after it is dropped: 21 of 50 once,
            # under the whole suite, the run 4x faster than real time).
            settle = time.monotonic() + 60.0
            while len(stamps) < 50 and time.monotonic() < settle:
                time.sleep(0.05)
            answer = probe.call(handle.get_result_async(), timeout=60.0)
            assert answer.status == GoalStatus.STATUS_SUCCEEDED and answer.result.message == "arrived", \
                answer.result.message
            gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
            assert len(stamps) >= 50 and max(gaps) <= 0.0100001, (len(stamps), max(gaps))  # every 10 ms of sim time
    finally:
        stop(run)
