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
                             "--param", "controller.current_limit=20.0")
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
