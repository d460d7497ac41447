"""Real time: when the controller is killed, the FOC's watchdog takes the torque to zero; a reset resumes."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import time

import pytest
from ament_index_python.packages import get_package_prefix
from conftest import Probe, start_run_system
from sc_bag.bag_reader import Bag
from sc_plant.cdr import decode_current_command, decode_drive_state
from std_srvs.srv import Trigger
from test_failures import _pid_of, _wait_for_steps

WATCHDOG = 0.05  # foc_node command_watchdog default [s]


@pytest.mark.realtime_timing  # passes 2 runs in 3 here: a scheduling hiccup of the FOC leaves stale duties applied
def test_killed_controller_torque_goes_to_zero_and_a_reset_resumes(tmp_path):
    controller_exe = pathlib.Path(get_package_prefix("sc_controller")) / "lib" / "sc_controller" / \
        "position_controller_node"
    # 150 Hz: a current loop that tolerates the 1-3 samples of command delay real time has here.
    run = start_run_system(tmp_path, "--mode", "realtime", "--duration", "6.0", "--keep-going",
                           "--param", "foc.current_bandwidth=150.0")
    restarted = None
    try:
        controller = _pid_of("position_controller_node")
        _wait_for_steps(tmp_path)
        time.sleep(1.0)
        os.kill(controller, signal.SIGKILL)
        time.sleep(1.0)
        restarted = subprocess.Popen([str(controller_exe), "--ros-args", "-p", "mode:=adaptive",
                                      "-p", "lockstep:=false", "-p", "use_sim_time:=true",
                                      "-p", "expected_command_subscribers:=2", "-p", "expected_state_subscribers:=1"],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        with Probe("reset_client") as probe:
            client = probe.node.create_client(Trigger, "/foc_node/reset_fault")
            assert client.wait_for_service(timeout_sec=20)
            deadline = time.monotonic() + 20
            while True:  # refused until the new controller's commands arrive
                answer = probe.call(client.call_async(Trigger.Request()))
                if answer.success and answer.message == "fault cleared":
                    break
                assert time.monotonic() < deadline, answer.message
                time.sleep(0.1)
        stdout, _ = run.communicate(timeout=120)
    finally:
        for proc in (run, restarted):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.communicate(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.communicate()
    assert "position_controller_node exited with code -9 during the run" in stdout
    bag = Bag(tmp_path)
    commands = [decode_current_command(m.data)[0] for m in bag.raw(["/drive/current_command"])]
    gaps = [(a, b) for a, b in zip(commands, commands[1:], strict=False) if b - a > 100_000_000]
    # The controller's absence is the longest gap (real time has shorter hiccups too).
    last_command, first_new_command = max(gaps, key=lambda gap: gap[1] - gap[0])
    assert first_new_command - last_command > 500_000_000
    drive = [decode_drive_state(m.data) for m in bag.raw(["/drive/state"])]
    timeout_at = last_command + round(WATCHDOG * 1e9)
    zero_from = timeout_at + 10_000_000  # within 10 ms of simulated time after the timeout
    silent = [abs(v[9]) for stamp, v, _ in drive if zero_from <= stamp < first_new_command]
    assert len(silent) > 100
    assert max(silent) < 1e-3  # electromagnetic torque [N m]: zero
    diagnostics = [m for _, _, m in bag.decoded(["/diagnostics"])]
    levels = [s.level for d in diagnostics for s in d.status if s.name.startswith("foc_node")]
    assert levels[:1] == [2] and 0 in levels  # ERROR when it latched, OK after the reset
    resumed = [abs(v[9]) for stamp, v, _ in drive if stamp > first_new_command + 200_000_000]
    assert resumed and max(resumed) > 10 * max(silent) + 1e-4  # the run continues under control
