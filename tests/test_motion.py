"""Motion commands on the distributed system: MoveSlider goals sent to position_controller_node's ~/move_slider with
launch_scripts/move_slider.py (the stand-in for `ros2 action send_goal`), as a user would, during a lock-step run.

A 0.1 m minimum-jerk move in 0.5 s and a 1 Hz reciprocation over the same stroke track within a tenth of a
millimetre and a fifth of one, drawing far less current than the paper's step; bad goals are refused with the
reason; a cancel decelerates and holds; a new goal preempts the running one."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
import threading
import time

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


def test_a_plain_rclpy_action_client_gets_refusals_with_their_reasons_and_feedback_at_100_hz(tmp_path):
    """Goals from another process's plain ActionClient: values the command-line client would stop before sending
    are refused by the server with the reason; a move's feedback comes every 10 ms of simulated time."""
    from conftest import Probe
    from rclpy.action import ActionClient
    from sc_interfaces.action import MoveSlider

    run = start_run_system(tmp_path, "--deployment", "composed", "--controller", "robust", "--duration", "120",
                           "--param", "controller.target_position=0.3431")
    try:
        with Probe("motion_probe") as probe:
            client = ActionClient(probe.node, MoveSlider, "/position_controller_node/move_slider")
            assert client.wait_for_server(timeout_sec=60.0)
            # The server's side of the discovery may lag this side's on a loaded machine: Fast DDS drops a response
            # to a client whose reader it has not matched yet ("failed to send response (timeout)").
            time.sleep(1.0)

            def send(feedback=None, **fields):
                handle = probe.call(client.send_goal_async(MoveSlider.Goal(**fields), feedback_callback=feedback))
                assert handle.accepted
                return probe.call(handle.get_result_async(), timeout=60.0).result

            for fields, reason in (({"target_position": float("nan")}, "target_position must be finite"),
                                   ({"target_position": 0.40, "duration": float("inf")}, "duration must be finite"),
                                   ({"target_position": 0.40, "profile": "spiral"}, "unknown profile 'spiral'"),
                                   ({"target_position": 0.40, "start_time": -math.inf}, "start_time must be finite")):
                result = send(**fields)
                assert result.message.startswith("refused: ") and reason in result.message, (fields, result.message)
            stamps = []
            result = send(lambda m: stamps.append(m.feedback.stamp.sec + m.feedback.stamp.nanosec * 1e-9),
                          target_position=0.40, duration=0.5)
            assert result.message == "arrived", result.message
            gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
            assert len(stamps) >= 50 and max(gaps) <= 0.0100001, (len(stamps), max(gaps))  # every 10 ms of sim time
    finally:
        stop(run)
