"""Scripted events (run_system --events, sc_system.events): parameter changes at simulated times and outages of the
controller's link, applied at a sample, deterministic in lock-step, recorded; the distributed run equals the reference
loop with the same file; a bad file is refused before anything starts."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from conftest import call_main, run_system
from sc_controller.goals import load_goals
from sc_model.timing import seconds
from sc_system.events import load_events, setups_at
from sc_system.parameters import node_parameter_tables
from sc_system.reference_loop import held_where_it_starts, make_setup, run_reference

GOALS = pathlib.Path(get_package_share_directory("sc_controller")) / "config" / "goals_example.yaml"
CONFIG = pathlib.Path(get_package_share_directory("sc_system")) / "config"
DURATION = 3.0


def _reference(events_file: pathlib.Path) -> dict[str, np.ndarray]:
    held = held_where_it_starts(make_setup("adaptive", "nominal"))
    setup, changes = setups_at(load_events(str(events_file), node_parameter_tables()), "adaptive", "nominal",
                               {"controller": {"target_position": held.target_position}})
    return run_reference(setup, DURATION, load_goals(str(GOALS), setup.nominal), None, changes)


def _bag_joints(out) -> np.ndarray:
    from sc_bag.bag_reader import Bag
    from sc_runtime.cdr import decode_joint_state

    return np.array([(seconds(stamp), *positions) for stamp, _, positions, _ in
                     (decode_joint_state(m.data) for m in Bag(out).raw(["/joint_states"]))])


def test_the_shipped_events_the_distributed_run_equals_the_reference_loop_and_the_bag_holds_the_change(tmp_path):
    result, run = run_system(tmp_path, "--deployment", "composed", "--goals", str(GOALS), "--events",
                             str(CONFIG / "events_example.yaml"), "--duration", str(DURATION))
    assert result.returncode == 0, result.stdout
    joints = _bag_joints(tmp_path)
    ref = _reference(CONFIG / "events_example.yaml")
    np.testing.assert_array_equal(joints[:, 0], ref["time"])
    assert np.max(np.abs(joints[:, 1] - ref["crank_angle"])) <= 1e-9
    assert np.max(np.abs(joints[:, 2] - ref["slider_position"])) <= 1e-9
    without = run_reference(held_where_it_starts(make_setup("adaptive", "nominal")), DURATION,
                            load_goals(str(GOALS), make_setup().nominal))
    assert np.max(np.abs(without["crank_angle"] - ref["crank_angle"])) > 1e-4  # the events changed the run
    # The change at its sample: the plant's log names the step (1.5 s = step 7500), the bag's /parameter_events
    # hold it, and the outage's 30 samples were lost (30 ms at 1 kHz) without a trip.
    plant_log = next((tmp_path / "logs").glob("composed*.log")).read_text()
    assert "step 7500: applied {'load_mass': 1.4}" in plant_log
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message
    from sc_bag.bag_reader import Bag

    changed = [(event.node, p.name, p.value.double_value)
               for m in Bag(tmp_path).raw(["/parameter_events"])
               for event in [deserialize_message(bytes(m.data), ParameterEvent)] for p in event.changed_parameters]
    assert ("/plant_node", "load_mass", 1.4) in changed
    assert run["reports"]["position_controller_node"]["metrics"]["link_lost_samples"] == 30
    assert run["reports"]["foc_node"]["metrics"]["fault"] == 0.0
    # sc_bag analyze marks them: the change among the parameter changes, the outage in its figure and summary.
    from sc_bag.analyze import analyze

    metrics = analyze([str(tmp_path)], tmp_path / "analysis")
    (summary,) = metrics.values()
    assert summary["outages"] == [{"from": 2.5, "to": pytest.approx(2.53)}]
    assert summary["parameter_changes"] >= 1 and (tmp_path / "analysis" / f"{tmp_path.name}.png").is_file()


def test_an_outage_past_the_watchdog_trips_the_drive_at_its_time_as_in_the_reference_loop(tmp_path):
    """The shipped trip example (80 ms from 2.5 s): the drive's watchdog, counting from the last command's due time,
    trips in lock-step at the first period more than 50 ms after it, exit 3; the ramp to zero and the latch are the
    reference loop's within 1e-9 rad, whose trace marks the trip from the next sample."""
    result, run = run_system(tmp_path, "--deployment", "composed", "--goals", str(GOALS), "--events",
                             str(CONFIG / "events_trip_example.yaml"), "--duration", "3.0")
    assert result.returncode == 3, result.stdout
    assert "TRIPPED: foc_node at 2.5492 s: no current command for more than 50 ms (the last came due at 2.4990 s)" \
        in result.stdout
    foc = run["reports"]["foc_node"]["metrics"]
    assert foc["fault"] == 1.0 and foc["faults"] == 1.0
    held = held_where_it_starts(make_setup("adaptive", "nominal"))
    setup, changes = setups_at(load_events(str(CONFIG / "events_trip_example.yaml"), node_parameter_tables()),
                               "adaptive", "nominal", {"controller": {"target_position": held.target_position}})
    ref = run_reference(setup, 3.0, load_goals(str(GOALS), setup.nominal), None, changes)
    assert ref["time"][np.argmax(ref["fault"] != 0.0)] == pytest.approx(2.550)
    joints = _bag_joints(tmp_path)
    assert np.max(np.abs(joints[:, 1] - ref["crank_angle"])) <= 1e-9


@pytest.mark.parametrize(("text", "reason"), [
    ("- {time: -1.0, set: {plant.load_mass: 1.0}}", "event 1: time must be a finite number of seconds >= 0"),
    ("- {time: 1.0, set: {plant.load_mass: -1.0}}", "event 1: plant.load_mass must be >= 0, got -1.0"),
    ("- {time: 1.0, set: {plant.rk4_substeps: 8}}", "plant.rk4_substeps cannot change while running"),
    ("- {time: 1.0, set: {pump.x: 1.0}}", "'pump.x' is not NODE.NAME with NODE one of plant, foc, controller"),
    ("- {time: 1.0, set: {controller.gain: 1.0}}", "controller has no parameter 'gain'"),
    ("- {time: 1.0, outage: 0.0}", "outage must be a finite duration > 0 s"),
    ("- {time: 1.0, set: {link.latency: 0.01}}", "the link changes at a time by an outage event, not by set"),
    ("- {time: 1.0, set: {controller.current_limit: 20.0}}", "below the drive's over-current trip"),
    ("- {time: 1.0}", "a mapping of time and either set or outage expected"),
    ("time: 1.0", "a list of events"),
])
def test_a_bad_events_file_gives_one_line_and_exit_code_2_before_anything_starts(tmp_path, text, reason):
    events = tmp_path / "events.yaml"
    events.write_text(text + "\n")
    out = tmp_path / "run"
    result = call_main("sc_launch.cli", ["--out", str(out), "--events", str(events)])
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("run_system: --events ") and reason in lines[0], lines
    assert result.stdout == "" and not out.exists()
