"""A node that stops answering or dies ends the run with an error that names it."""

from __future__ import annotations

import json
import os
import signal
import time

from conftest import DOMAIN_ID, _processes_in_domain, pid_of, start_run_system, stop, wait_for_steps
from sc_bag.bag_reader import Bag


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


def test_a_real_time_run_starved_on_purpose_says_so_and_exits_4(tmp_path):
    """The composed process stopped (SIGSTOP) for 0.5 s of a 2 s real-time run: at least the 2500 periods of the
    stop are done more than a period late, a quarter of the run, beyond the 1 % a real-time run may miss, whatever the
    machine's speed: the result line says NOT REAL TIME and the exit code is 4 (a trip beside it is said too). The
    run still reports its timing (a clean run at 5 kHz is make test-realtime's: tests/test_realtime.py)."""
    out = tmp_path / "starved"
    proc = start_run_system(out, "--mode", "realtime", "--duration", "2.0", "--deployment", "composed",
                            "--param", "plant.pwm_watchdog=5.0", "--param", "foc.command_watchdog=5.0")
    try:
        composed = pid_of("composed", run=out)
        wait_for_steps(out, process="composed")
        os.kill(composed, signal.SIGSTOP)
        time.sleep(0.5)
        os.kill(composed, signal.SIGCONT)
        stdout, _ = proc.communicate(timeout=120)
    finally:
        stop(proc)
    assert proc.returncode == 4, stdout
    verdict = next(line for line in stdout.splitlines() if line.strip().startswith("result"))
    assert "NOT REAL TIME: " in verdict and "% of the periods more than a period late" in verdict, verdict
    run = json.loads((out / "run.json").read_text())
    assert run["not_real_time"] and run["not_real_time"] in verdict
    plant = run["reports"]["plant_node"]["metrics"]
    assert plant["simulated_time"] == 2.0, plant
    assert plant["missed_deadlines"] >= 2500 and plant["missed_deadlines_in_stalls"] >= 1, plant
    assert plant["achieved_rate"] > 0 and plant["latency_p99"] >= plant["latency_p50"] > 0, plant
    assert 0 <= plant["missed_deadlines_in_stalls"] <= plant["missed_deadlines"] <= plant["steps"] + 1
    assert 0 <= plant["commands_late"] <= plant["steps"] + 1  # every step, the last included, can miss
    assert "missed deadlines" in stdout and "commands late" in stdout
    # The CPU per period of the plant's process and, of it, the loop's polling toward the deadlines (apart from the
    # period's work; tests/test_runtime_polling.py): in run.json and the summary.
    cpu, polled = plant["cpu_time"] / plant["steps"], plant["polling_time"] / plant["steps"]
    loop = plant["loop_cpu_time"] / plant["steps"]  # the loop's thread; the rest the middleware's threads
    assert 0.0 <= polled < cpu and 0.0 < loop <= cpu, plant
    assert (f"CPU per period         {cpu * 1e6:.0f} us in the plant's process, {polled * 1e6:.0f} us of it polling "
            f"toward the deadlines: the period's work {(cpu - polled) * 1e6:.0f} us (the loop's "
            f"{(loop - polled) * 1e6:.0f}, the middleware's threads {(cpu - loop) * 1e6:.0f})") in stdout, stdout
    # The controller link's latency on the drive's clock (a position sample at the FOC to its command's receipt):
    # p50 / p99 / max in run.json, the summary and, over the last second, the FOC's /diagnostics.
    foc = run["reports"]["foc_node"]["metrics"]
    link = [foc[f"controller_link_{q}"] for q in ("p50", "p99", "max")]
    assert 0 < link[0] <= link[1] <= link[2], foc
    assert f"controller link        p50 {link[0] * 1e6:.0f} us, p99 {link[1] * 1e6:.0f} us" in stdout, stdout
    keys = {kv.key for _, _, array in Bag(out).decoded(["/diagnostics"]) for status in array.status
            if status.name == "foc_node" for kv in status.values}
    assert {f"controller link latency {q}, last period [us]" for q in ("p50", "p99", "max")} <= keys, keys
