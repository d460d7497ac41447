"""Real time at 5 kHz with the drive's default parameters, composed, recorder on: the drive does not trip, the
plant keeps pace, every sample is answered within its period, and the run ends where the lock-step run ends."""

from __future__ import annotations

import pytest
from conftest import run_system

DURATION = 10.0


# Wall-clock timing on a shared 2-core machine (`make test-realtime`; the bench rows are the measure).
@pytest.mark.realtime_timing
def test_composed_real_time_holds_5_khz_with_the_default_drive_parameters(tmp_path):
    lockstep, lock_run = run_system(tmp_path / "lockstep", "--deployment", "composed", "--duration", str(DURATION))
    realtime, rt_run = run_system(tmp_path / "realtime", "--deployment", "composed", "--mode", "realtime",
                                  "--duration", str(DURATION))
    assert lockstep.returncode == 0, lockstep.stdout
    assert realtime.returncode == 0, realtime.stdout  # no trip, no watchdog (exit code 3 otherwise)
    plant = rt_run["reports"]["plant_node"]["metrics"]
    assert plant["fault"] == 0.0 and plant["faults"] == 0.0 and rt_run["trips"] == []
    assert plant["achieved_rate"] >= 0.99 * 5000.0, plant
    assert plant["latency_p99"] < 200e-6, plant  # each step integrates with the duties of its own sample
    errors = [run["reports"]["position_controller_node"]["metrics"]["final_error"] for run in (lock_run, rt_run)]
    assert abs(errors[1] - errors[0]) <= 1e-3, errors
