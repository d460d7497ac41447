"""Real time, the drive deployment (the plant and the FOC in one process, the controller in its own): the drive's
reaction to a lost controller (CiA 402's communication-loss reaction) across the split. The controller's process
stopped (SIGSTOP) until the drive has tripped, and for half a second more: the FOC's command watchdog ramps iq* to
zero and latches; continued (SIGCONT), the controller commands again but the drive stays latched until a reset (none
is sent here); the adaptive estimates do not wind up across the pause nor while the drive reports the fault. Every
check is on what happened in simulated time (stamps), none on wall-clock rates or latencies."""

from __future__ import annotations

import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import pytest
from conftest import DOMAIN_ID, ROOT, _processes_in_domain, pid_of, start_run_system, stop, wait_for_steps
from sc_bag.analyze import load_run
from sc_bag.bag_reader import Bag
from sc_model.protection import FAULT_COMMAND_TIMEOUT
from sc_plant.config import load_plant_params
from sc_runtime.cdr import decode_current_command, decode_drive_state

FOC_WATCHDOG = 0.05  # foc_node command_watchdog (controller.yaml) [s]
RAMP_RATE = 2000.0  # foc_node ramp_rate [A/s]
DURATION = 8.0  # [s] simulated (room for a reset of a trip at the start, below: seconds on a loaded machine)
PAUSE = 0.5  # how long the controller's process stays stopped after the drive tripped [s of wall time]
SETTLE = 0.02  # [s of simulated time] after the ramp, for the current loop to bring the current to zero (~1 ms)
ZERO_TORQUE = 0.02  # [N m]: "zero", under 1 % of the motor's rated 2.6 N m (as tests/test_watchdogs.py)
TRIP = re.compile(r"foc_node at (\d+\.\d+) s: no current command for more than 50 ms "
                  r"\(the last came due at (\d+\.\d+) s\): iq\* ramps to zero")
FOC_TRIP_LOGGED = "[foc_node]: fault at "  # the drive's log line of a trip of the FOC


def _trips_logged(log: pathlib.Path) -> int:
    """How many trips of the FOC the run's ``log`` holds so far."""
    return log.read_text().count(FOC_TRIP_LOGGED) if log.exists() else 0


def _wait_for_trips(log: pathlib.Path, count: int, timeout: float) -> bool:
    """Whether the run's ``log`` holds ``count`` trips of the FOC within ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while _trips_logged(log) < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _foc_statuses(bag: Bag) -> list[tuple[int, int, dict[str, str]]]:
    """(stamp [ns], level, key-values) of every status of foc_node on /diagnostics in the bag; the stamp is the FOC's
    last sample's when it reported (simulated time, whatever the recorder's lag)."""
    return [(array.header.stamp.sec * 1_000_000_000 + array.header.stamp.nanosec,
             status.level[0] if isinstance(status.level, bytes) else status.level,
             {kv.key: kv.value for kv in status.values})
            for _, _, array in bag.decoded(["/diagnostics"]) for status in array.status
            if status.name == "foc_node"]


def test_a_stopped_controller_trips_the_drives_command_watchdog_which_stays_latched_and_nothing_winds_up(tmp_path):
    out = tmp_path / "run"
    # load_disturbance: the 5 N force needs a steady iq* (0.15-1.1 A seen), so the drive applies a current until it
    # trips.
    proc = start_run_system(out, "--mode", "realtime", "--deployment", "drive", "--controller", "adaptive",
                            "--case", "load_disturbance", "--duration", str(DURATION))
    log = out / "logs" / "drive.log"
    controller, tripped, earlier = None, False, 0
    try:
        controller = pid_of("position_controller_node", run=out)
        wait_for_steps(out, process="drive")
        time.sleep(0.5)  # into the step: iq* well away from zero, the estimates moving
        earlier = _trips_logged(log)
        if earlier:  # a starved machine delayed the controller's first answers past the watchdog: the drive tripped
            reset = subprocess.run([sys.executable, str(ROOT / "launch_scripts" / "reset_fault.py"), "/foc_node"],
                                   capture_output=True, text=True, timeout=60)  # (granted: commands are back)
            assert reset.returncode == 0, reset.stdout + reset.stderr
            time.sleep(0.5)
        os.kill(controller, signal.SIGSTOP)  # alive, but it takes and answers nothing
        try:
            # Stopped until the drive, running on, has tripped (a starved machine may stall the drive's process too:
            # its watchdog counts simulated time), then for PAUSE more.
            tripped = _wait_for_trips(log, earlier + 1, timeout=60.0)
            time.sleep(PAUSE)
        finally:
            os.kill(controller, signal.SIGCONT)
        stdout, _ = proc.communicate(timeout=120)
    finally:
        if controller is not None:
            try:
                os.kill(controller, signal.SIGCONT)  # never left stopped, whatever failed
            except ProcessLookupError:
                pass
        stop(proc)
    assert _processes_in_domain(DOMAIN_ID) == []  # everything stopped, the paused controller included
    assert tripped, f"no trip logged with the controller stopped:\n{stdout}"

    # The summary: the FOC's watchdog fired, when and why (exit 3; on a starved machine 4, NOT REAL TIME, with the
    # trip beside it, as the realtime_timing tests of tests/test_drive_protection.py accept), and nothing else.
    assert proc.returncode in (3, 4), stdout
    verdict = next(line for line in stdout.splitlines() if line.strip().startswith("result"))
    assert "TRIPPED: foc_node at " in verdict and (proc.returncode == 3) == ("NOT REAL TIME" not in verdict), verdict
    run = json.loads((out / "run.json").read_text())
    assert len(run["trips"]) == earlier + 1 and run["trips"][-1] in verdict, run["trips"]
    assert all(", cleared at " in trip for trip in run["trips"][:-1]), run["trips"]  # (one at the start, reset)
    trip_s, last_s = (float(v) for v in TRIP.fullmatch(run["trips"][-1]).groups())
    # Tripped once the last command it had was more than the watchdog old (at the first sample after: 0.2 ms; stamps
    # printed to 0.1 ms; a generous 10 ms of simulated time allowed).
    assert FOC_WATCHDOG - 1e-4 < trip_s - last_s < FOC_WATCHDOG + 0.01, (trip_s, last_s)
    foc = run["reports"]["foc_node"]["metrics"]
    assert (foc["fault"], foc["faults"]) == (FAULT_COMMAND_TIMEOUT, earlier + 1), foc  # latched to the end

    bag = Bag(out)
    commands = [decode_current_command(m.data)[:2] for m in bag.raw(["/drive/current_command"])]
    last_ns, trip_ns = round(last_s * 1e9), round(trip_s * 1e9)
    iq_last = next(iq for stamp, iq in commands if stamp == last_ns)  # the last command the FOC had
    kt = load_plant_params().torque_constant  # [N m/A]
    assert kt * abs(iq_last) > 2 * ZERO_TORQUE, iq_last  # (0.15-1.1 A seen with the force: 0.1-0.7 N m)
    # After SIGCONT the controller commands again (its first answers may be to samples stamped within the pause, the
    # last its transport kept), far from zero: the latched drive does not apply them.
    # (At least 0.1 s of them at 1 kHz: the trip comes at 1-2 s, or after 5 s on a loaded machine that first tripped at
    # the start and took seconds to reset it; 313 seen then.)
    after_trip = [iq for stamp, iq in commands if stamp > trip_ns]
    assert len(after_trip) > 100 and max(abs(iq) for iq in after_trip) > 0.1, (trip_s, earlier, len(after_trip))

    # The bag's drive: the last command held until the watchdog fired (the torque Kt iq*, to 1 %), then iq* ramped to
    # zero at 2000 A/s and the current (the torque) stays zero to the end of the run, SIGCONT and the new commands
    # included.
    drive = [(stamp, values.torque) for stamp, values, _, _ in map(decode_drive_state,
                                                                    (m.data for m in bag.raw(["/drive/state"])))]
    # (On a starved machine, exit 4, the plant catches up on missed deadlines with the FOC's newest duties, computed
    # for an earlier sample: the current settles off its reference, by 20 % once under the whole suite; the command is
    # held all the same.)
    held = [torque for stamp, torque in drive if last_ns + 5_000_000 <= stamp < trip_ns]
    tolerance = 0.01 if proc.returncode == 3 else 0.25
    assert len(held) > 100 and all(abs(torque - kt * iq_last) < tolerance * kt * abs(iq_last) for torque in held), \
        (kt * iq_last, min(held), max(held), proc.returncode)
    zero_from = trip_ns + round((abs(iq_last) / RAMP_RATE + SETTLE) * 1e9)
    silent = [abs(torque) for stamp, torque in drive if stamp >= zero_from]
    assert len(silent) > 2500 and max(silent) < ZERO_TORQUE, max(silent)  # (> 0.5 s of samples)
    assert drive[-1][0] == round(DURATION * 1e9)  # to the end

    # /diagnostics: the FOC OK, then ERROR from the trip to the end of the run, with its fault and reason; at the trip
    # iq* applied is still the last command, from then on zero.
    statuses = _foc_statuses(bag)
    levels = [level for _, level, _ in statuses if level != 1]  # (not the WARN of waiting to start)
    assert [level for i, level in enumerate(levels) if i == 0 or levels[i - 1] != level] == [0, 2] * (earlier + 1)
    # (By the statuses' stamps: the recorder logs a status at the newest loop stamp it has taken, and a real-time loop
    # behind its deadlines takes its batch up to 20 ms late, so a log time may fall after the ramp: seen on CI.)
    faulted = [(stamp, values) for stamp, level, values in statuses if level == 2 and stamp >= trip_ns]
    assert faulted[0][0] == trip_ns, (faulted[0][0], trip_ns)  # published at the sample that tripped
    assert faulted[-1][0] == round(DURATION * 1e9), faulted[-1][0]
    assert all(values["fault"] == str(FAULT_COMMAND_TIMEOUT) and "no current command for more than 50 ms"
               in values["fault reason"] for _, values in faulted)
    assert abs(float(faulted[0][1]["iq* applied [A]"]) - iq_last) < 1e-4
    assert all(float(values["iq* applied [A]"]) == 0.0 for stamp, values in faulted if stamp >= zero_from)

    # The controller's estimates: they moved before the pause, and hold from its last sample before the pause to the
    # end (no wind-up over the pause, nor while the drive reports the fault, which the controller heard). Its last
    # sample before the pause is the FOC's last command's, or one of the next few (lost on the way, best effort): the
    # one before its first gap of more than 10 ms after that (resumed, it may first answer a few samples stamped
    # within the pause, the last its transport kept, then the newest; all after the gap).
    states = [(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg.beta_hat, msg.gamma_hat)
              for _, _, msg in bag.decoded(["/controller/state"])]
    stamps = [stamp for stamp, _, _ in states]
    paused = next(a for a, b in zip(stamps, stamps[1:], strict=False) if a >= last_ns and b - a > 10_000_000)
    assert paused - last_ns < 20_000_000, (last_ns, paused)
    # (They moved at most samples before it: on a loaded machine the controller's samples have gaps, after each of
    # which the law holds them for GAP_HOLD samples; 61 distinct values of ~500 samples seen under the whole suite.)
    assert len({(beta, gamma) for stamp, beta, gamma in states if stamp <= paused}) > 20
    after = {(beta, gamma) for stamp, beta, gamma in states if stamp >= paused}
    assert len(after) == 1, sorted(after)[:5]
    controller_statuses = [{kv.key: kv.value for kv in status.values} for _, _, array in bag.decoded(["/diagnostics"])
                           for status in array.status if status.name == "position_controller_node"]
    assert controller_statuses[-1]["adaptation held (drive faults)"] == "foc_node"

    # The bag's analysis shades the trip from its sample to the end (sc_bag.analyze, by the FOC's statuses' stamps;
    # times from the first /controller/state sample), and a trip reset at the start from then to its clearing.
    foc_faults = [(start, end) for start, end, node, _ in load_run(out).faults if node == "foc_node"]
    assert len(foc_faults) == earlier + 1 and foc_faults[-1] == (pytest.approx((trip_ns - stamps[0]) * 1e-9), None), \
        foc_faults
    assert all(end is not None and 0 <= start < end for start, end in foc_faults[:-1]), foc_faults
