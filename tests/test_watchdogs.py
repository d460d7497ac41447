"""Real time: the drive's watchdogs. A killed controller: the FOC ramps iq* to zero. A killed FOC: the
power stage trips to zero voltage. Both latch, are in the bag, and a reset after a restart resumes the run."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import pytest
from ament_index_python.packages import get_package_prefix
from conftest import ROOT, Probe, pid_of, start_run_system, stop, wait_for_steps
from sc_bag.bag_reader import Bag
from sc_model.protection import FAULT_COMMAND_TIMEOUT, FAULT_NONE
from sc_runtime.cdr import decode_current_command, decode_drive_fault, decode_drive_state, decode_pwm
from std_srvs.srv import Trigger

FOC_WATCHDOG = 0.05  # foc_node command_watchdog default [s]
PWM_WATCHDOG = 0.25  # plant_node pwm_watchdog in these runs [s] (the default 2 periods does not hold here)
PERIOD_NS = 200_000
ZERO_TORQUE = 0.02  # [N m]: "zero", under 1 % of the motor's rated 2.6 N m (Kt 0.6732 N m/A x 3.9 A)
# Real time on this 2-core machine: a current loop that tolerates the 1-3 samples of command delay
# real time has here, a plant watchdog above the command ages seen in normal running (up to 0.13 s),
# and an over-current trip above the overshoots late commands cause here (seen: 12.5 A).
REALTIME_ARGS = ("--mode", "realtime", "--keep-going", "--param", "foc.current_bandwidth=150.0",
                 "--param", f"plant.pwm_watchdog={PWM_WATCHDOG}", "--param", "plant.drive_current_limit=25.0")


def _executable(package: str, name: str) -> str:
    return str(pathlib.Path(get_package_prefix(package)) / "lib" / package / name)


class ResetClient(Probe):
    """Calls a node's ~/reset_fault (std_srvs/Trigger)."""

    def __init__(self, service: str) -> None:
        super().__init__("reset_client")
        self.client = self.node.create_client(Trigger, service)
        self.lost_answers = 0

    def __enter__(self) -> ResetClient:
        super().__enter__()
        assert self.client.wait_for_service(timeout_sec=20)
        return self

    def reset(self) -> Trigger.Response:
        """One call; asked again when the answer does not come (a server may answer before it has matched
        the client's response reader, and then the answer is lost: a known race of ROS 2 services)."""
        for _ in range(5):
            try:
                return self.call(self.client.call_async(Trigger.Request()), timeout=2.0)
            except TimeoutError:
                self.lost_answers += 1
        raise AssertionError("no answer from the reset service in five calls")

    def reset_when_possible(self, timeout: float = 20.0, no_fault_is_fine: bool = False) -> list[str]:
        """Call until the fault is cleared (or, if ``no_fault_is_fine``, there is none); return the refusals."""
        refusals = []
        deadline = time.monotonic() + timeout
        while True:
            lost_before = self.lost_answers
            answer = self.reset()
            if answer.success and (answer.message == "fault cleared" or
                                   (answer.message == "no fault" and (no_fault_is_fine or
                                                                      self.lost_answers > lost_before))):
                return refusals  # cleared (by this call, or by one whose answer was lost)
            if not answer.success:
                refusals.append(answer.message)
            assert time.monotonic() < deadline, answer.message
            time.sleep(0.1)


def _longest_gap(stamps: list[int]) -> tuple[int, int]:
    """(last stamp before, first stamp after) the longest gap between consecutive stamps [ns]."""
    return max(zip(stamps, stamps[1:], strict=False), key=lambda gap: gap[1] - gap[0])


def _diagnostic_levels(bag: Bag, node: str) -> list[int]:
    """The node's OK and ERROR /diagnostics levels in the bag (not the WARNs of waiting to start or of drops),
    each run of equal levels once (a status comes every second)."""
    levels = [level for level in (s.level[0] if isinstance(s.level, bytes) else s.level
                                  for _, _, d in bag.decoded(["/diagnostics"]) for s in d.status
                                  if s.name.startswith(node)) if level != 1]
    return [level for i, level in enumerate(levels) if i == 0 or levels[i - 1] != level]


# The FOC process of a real-time run here stalls for 15-40 ms now and then (the PWM stream of the bag
# shows it, also in normal running); a stall right after the controller dies keeps stale duties in
# force past the 10 ms this asserts. So this runs in `make test-realtime`, not in `make test`.
@pytest.mark.realtime_timing
def test_killed_controller_torque_goes_to_zero_and_a_reset_resumes(tmp_path):
    run = start_run_system(tmp_path, "--duration", "10.0", *REALTIME_ARGS)  # time for a restart here
    restarted = None
    try:
        controller = pid_of("position_controller_node")
        wait_for_steps(tmp_path)
        time.sleep(1.0)
        os.kill(controller, signal.SIGKILL)
        time.sleep(1.0)
        restarted = subprocess.Popen([_executable("sc_controller", "position_controller_node"), "--ros-args",
                                      "-p", "mode:=adaptive", "-p", "lockstep:=false", "-p", "use_sim_time:=true",
                                      "-p", "expected_command_subscribers:=2", "-p", "expected_state_subscribers:=1"],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        with ResetClient("/foc_node/reset_fault") as client:
            refusals = client.reset_when_possible()  # refused until the new controller's commands arrive
        stdout, _ = run.communicate(timeout=120)
    finally:
        stop(run, restarted)
    assert "position_controller_node exited with code -9 during the run" in stdout
    assert set(refusals) <= {"current commands have not returned"}
    bag = Bag(tmp_path)
    commands = [decode_current_command(m.data)[0] for m in bag.raw(["/drive/current_command"])]
    last_command, first_new_command = _longest_gap(commands)  # the controller's absence
    assert first_new_command - last_command > 500_000_000
    drive = [decode_drive_state(m.data) for m in bag.raw(["/drive/state"])]
    timeout_at = last_command + round(FOC_WATCHDOG * 1e9)
    zero_from = timeout_at + 10_000_000  # within 10 ms of simulated time after the timeout
    silent = [abs(v[9]) for stamp, v, _, _ in drive if zero_from <= stamp < first_new_command]
    assert len(silent) > 100
    assert max(silent) < ZERO_TORQUE
    assert _diagnostic_levels(bag, "foc_node")[-2:] == [2, 0]  # ERROR when it latched, OK after the reset
    resumed = [abs(v[9]) for stamp, v, _, _ in drive if stamp > first_new_command + 200_000_000]
    assert resumed and max(resumed) > 10 * max(silent) + 1e-4  # the run continues under control


WATCHDOG_REASON = re.compile(r"last answered (\d+\.\d+) s, came at (\d+\.\d+) s"
                             r"(?:; (\d+\.\d+) ms of simulated time caught up meanwhile)?\)")


# Real time on this shared 2-core machine: passed 7 of the last 9 runs here (the failures were stalls of the whole
# machine, e.g. a restart taking 7 s or a later over-current trip); `make test-realtime` runs it.
@pytest.mark.realtime_timing
def test_killed_foc_trips_the_power_stage_to_zero_voltage_until_a_reset(tmp_path):
    run = start_run_system(tmp_path, "--duration", "12.0", *REALTIME_ARGS)  # time for a restart here (seen: 7 s)
    restarted = None
    try:
        foc = pid_of("foc_node")
        wait_for_steps(tmp_path)
        time.sleep(1.0)
        with ResetClient("/plant_node/reset_fault") as client:
            os.kill(foc, signal.SIGKILL)
            time.sleep(PWM_WATCHDOG + 0.5)
            refused = subprocess.run([sys.executable, str(ROOT / "launch_scripts" / "reset_fault.py"), "/plant_node"],
                                     capture_output=True, text=True, timeout=60)  # no FOC: the trip stays
            restarted = subprocess.Popen([_executable("sc_controller", "foc_node"), "--ros-args",
                                          "-p", "lockstep:=false", "-p", "use_sim_time:=true",
                                          "-p", "current_bandwidth:=150.0", "-p", "expected_pwm_subscribers:=2"],
                                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            refusals = client.reset_when_possible()
        with ResetClient("/foc_node/reset_fault") as foc:  # the new FOC's watchdog may have tripped as it started
            foc.reset_when_possible(no_fault_is_fine=True)
        stdout, _ = run.communicate(timeout=120)
    finally:
        stop(run, restarted)
    assert "foc_node exited with code -9 during the run" in stdout
    assert (refused.returncode, refused.stdout) == (1, "/plant_node: PWM commands have not returned\n")
    assert set(refusals) <= {"PWM commands have not returned"}
    bag = Bag(tmp_path)
    pwm = [decode_pwm(m.data)[0] for m in bag.raw(["/drive/pwm_command"])]
    last_pwm, first_new_pwm = _longest_gap(pwm)  # the FOC's absence
    assert first_new_pwm - last_pwm > 500_000_000
    drive = [(decode_drive_state(m.data), decode_drive_fault(m.data)) for m in bag.raw(["/drive/state"])]
    faulted = [(stamp, reason) for (stamp, _, _, _), (code, reason) in drive if code == FAULT_COMMAND_TIMEOUT]
    trip, reason = faulted[0]
    assert "no PWM command for more than 250 ms" in reason
    # Tripped once the plant had run the watchdog's 250 ms of wall time since the last command came (a stall counted
    # as one period): 250 ms of simulated time after it came plus what the plant caught up meanwhile (steps back to
    # back after a stall: 19-31 ms here with one process per node), never before the last recorded command's 250 ms.
    answered, came, caught_up = WATCHDOG_REASON.search(reason).groups()
    assert float(answered) <= float(came) and trip >= last_pwm + round(PWM_WATCHDOG * 1e9) - 200_000, (trip, reason)
    caught_up_ns = round(float(caught_up or 0.0) * 1e6)
    assert abs(trip - round(float(came) * 1e9) - round(PWM_WATCHDOG * 1e9) - caught_up_ns) <= 1_000_000, (trip, reason)
    cleared = next(stamp for (stamp, _, _, _), (code, _) in drive if stamp > trip and code == FAULT_NONE)
    assert cleared > first_new_pwm  # the reset succeeded only once the new FOC's commands arrived
    # Zero voltage from the trip until the reset, PWM commands of the new FOC included (a sample reports the
    # voltage of the period before it: the first faulted one that of the period the trip zeroed, the first
    # cleared one that of the period the reset let through).
    volts = [max(abs(v) for v in values[6:9]) for (stamp, values, _, _), _ in drive if trip <= stamp < cleared]
    assert len(volts) > 1000 and max(volts) == 0.0
    # OK at start, ERROR at the trip, OK at the reset (then maybe an over-current trip of a stalled real-time loop).
    assert _diagnostic_levels(bag, "plant_node")[:3] == [0, 2, 0]
    resumed = [max(abs(v) for v in values[6:9]) for (stamp, values, _, _), _ in drive if stamp > cleared + PERIOD_NS]
    assert resumed and max(resumed) > 0.05  # voltage applied again [V] (exactly 0 while tripped): the run goes on
