"""A node that stops answering or dies ends the run with an error that names it."""

from __future__ import annotations

import os
import signal

from conftest import DOMAIN_ID, _processes_in_domain, pid_of, start_run_system, wait_for_steps


def test_a_frozen_foc_times_out_naming_the_node_and_the_stamp(tmp_path):
    run = start_run_system(tmp_path, "--duration", "3.0", "--param", "plant.step_timeout=1.0")
    try:
        foc = pid_of("foc_node")
        wait_for_steps(tmp_path)
        os.kill(foc, signal.SIGSTOP)  # alive, but it answers nothing any more
        stdout, _ = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 1
    assert "plant_node: timed out after 1 s waiting for /drive/pwm_command from foc_node with stamp" in stdout
    assert "FAILED" in stdout
    assert _processes_in_domain(DOMAIN_ID) == []  # everything stopped, the frozen node included


def test_a_killed_controller_ends_the_run_and_everything_stops(tmp_path):
    run = start_run_system(tmp_path, "--duration", "3.0")
    try:
        controller = pid_of("position_controller_node")
        wait_for_steps(tmp_path)
        os.kill(controller, signal.SIGKILL)
        stdout, _ = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 1
    assert "position_controller_node exited with code -9 during the run" in stdout
    assert _processes_in_domain(DOMAIN_ID) == []


def test_ctrl_c_stops_every_node_cleanly(tmp_path):
    run = start_run_system(tmp_path, "--duration", "3.0")
    try:
        wait_for_steps(tmp_path)
        run.send_signal(signal.SIGINT)
        stdout, _ = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 1  # an interrupted run is not a successful one
    assert "interrupted" in stdout
    assert "Traceback" not in stdout
    assert _processes_in_domain(DOMAIN_ID) == []


def test_real_time_mode_runs_and_reports_its_timing(tmp_path):
    """What a real-time run reports, whatever the machine's speed: on a busy machine a late command may trip the
    FOC's watchdog (exit code 3, said in the result line), so only that is allowed beside a clean run (a clean run
    at 5 kHz is make test-realtime's: tests/test_realtime.py)."""
    from conftest import run_system

    result, run = run_system(tmp_path, "--mode", "realtime", "--duration", "0.5", "--deployment", "composed")
    assert result.returncode in (0, 3), result.stdout
    assert (result.returncode == 3) == ("TRIPPED: " in result.stdout), result.stdout
    plant = run["reports"]["plant_node"]["metrics"]
    assert plant["simulated_time"] == 0.5, plant
    assert plant["achieved_rate"] > 0 and plant["latency_p99"] >= plant["latency_p50"] > 0, plant
    assert 0 <= plant["missed_deadlines_in_stalls"] <= plant["missed_deadlines"] <= plant["steps"] + 1
    assert 0 <= plant["commands_late"] <= plant["steps"] + 1  # every step, the last included, can miss
    assert "missed deadlines" in result.stdout and "commands late" in result.stdout
