"""The drive enforces its own current limit, whatever the controller asks: an over-current trips the power
stage to zero voltage (latched), in the bag and on /diagnostics, exactly as the reference loop models it."""

from __future__ import annotations

import pytest
from conftest import run_system
from sc_bag.bag_reader import Bag
from sc_model.protection import FAULT_NONE, FAULT_OVERCURRENT, peak_phase_current
from sc_runtime.cdr import decode_drive_fault, decode_drive_state
from sc_system.reference_loop import make_setup, run_reference

DRIVE_LIMIT = 4.0  # [A], below the 5.2 A the controller asks for at the start (it is allowed 20 A here)


def test_an_overcurrent_trips_the_drive_whatever_the_controller_asks(tmp_path):
    result, run = run_system(tmp_path, "--duration", "1.0", "--param", f"plant.drive_current_limit={DRIVE_LIMIT}",
                             "--param", "controller.current_limit=20.0",
                             "--param", "controller.drive_current_limit=25.0")  # a controller told a wrong trip
    assert result.returncode == 3, result.stdout  # the run went through, but the drive tripped: it says so
    assert "TRIPPED: plant_node at " in result.stdout and f"beyond the drive's limit {DRIVE_LIMIT:g} A" in result.stdout
    bag = Bag(tmp_path)
    samples = [(decode_drive_state(m.data), decode_drive_fault(m.data)) for m in bag.raw(["/drive/state"])]
    codes = [code for _, (code, _) in samples]
    first = codes.index(FAULT_OVERCURRENT)
    assert set(codes[:first]) == {FAULT_NONE} and set(codes[first:]) == {FAULT_OVERCURRENT}  # latched
    (trip_stamp, values, _, _), (_, reason) = samples[first]
    peak = peak_phase_current(values[:3])
    assert peak > DRIVE_LIMIT and all(peak_phase_current(v[:3]) <= DRIVE_LIMIT for (_, v, _, _), _ in samples[:first])
    assert f"beyond the drive's limit {DRIVE_LIMIT:g} A" in reason
    # Zero voltage from the period after the trip to the end of the run.
    assert all(v[6:9] == (0.0, 0.0, 0.0) for (_, v, _, _), _ in samples[first + 1:])
    assert len(samples) - first > 1000
    levels = [level for level in (s.level[0] if isinstance(s.level, bytes) else s.level
                                  for _, _, d in bag.decoded(["/diagnostics"]) for s in d.status
                                  if s.name.startswith("plant")) if level != 1]  # (WARN: waiting to start)
    assert [level for i, level in enumerate(levels) if i == 0 or levels[i - 1] != level] == [0, 2]
    # OK, then the trip's ERROR from then on (a status every second of wall time, and at once on the trip)
    assert run["reports"]["plant_node"]["metrics"]["fault"] == FAULT_OVERCURRENT
    # The reference loop models the same power stage: the distributed run equals it.
    ref = run_reference(make_setup("adaptive", "nominal", plant_overrides={"drive_current_limit": DRIVE_LIMIT},
                                   controller_overrides={"current_limit": 20.0}), 1.0)
    assert list(ref["fault"]).count(FAULT_OVERCURRENT) > 0
    final = run["reports"]["position_controller_node"]["metrics"]["final_slider_position"]
    assert final == pytest.approx(ref["slider_position"][-1], abs=1e-12)


def test_in_real_time_the_adaptation_holds_while_the_drive_is_tripped(tmp_path):
    """The controller learns of the trip from /diagnostics (at once on the trip, not from a 5 kHz topic) and its
    estimates stop integrating: no wind-up while the drive applies nothing (they moved freely before). Composed, the
    trip's status reaches the controller inside the process ahead of the next sample, whatever the machine's speed:
    held from the first sample after the trip (through the middleware it came 25-40 ms late at a run's start)."""
    result, _ = run_system(tmp_path, "--duration", "2.0", "--mode", "realtime", "--deployment", "composed",
                           "--param", f"plant.drive_current_limit={DRIVE_LIMIT}",
                           "--param", "controller.current_limit=20.0", "--param", "controller.drive_current_limit=25.0")
    # 3, or on a slow day 4 (not real time: the result line says so, and the trip beside it).
    assert result.returncode in (3, 4) and "TRIPPED: plant_node at " in result.stdout, result.stdout
    bag = Bag(tmp_path)
    trip = next(m.log_time for m in bag.raw(["/drive/state"]) if decode_drive_fault(m.data)[0] == FAULT_OVERCURRENT)
    states = [(log_time, msg.beta_hat, msg.gamma_hat) for _, log_time, msg in bag.decoded(["/controller/state"])]
    after = {(b, g) for t, b, g in states if t > trip}
    assert len(after) == 1, (trip, sorted(after)[:5])  # held from the first sample after the trip
    # Lock-step does not listen (its samples alone decide a run): there the estimates wind up, as they did in real
    # time before (the reference loop of the same setting).
    ref = run_reference(make_setup("adaptive", "nominal", plant_overrides={"drive_current_limit": DRIVE_LIMIT},
                                   controller_overrides={"current_limit": 20.0}), 2.0)
    assert len({(b, g) for t, b, g in zip(ref["time"], ref["beta_hat"], ref["gamma_hat"], strict=True)
                if t > trip * 1e-9 + 0.5}) > 100
