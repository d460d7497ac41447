"""Running it the ROS way: live /diagnostics of every node, and summaries that tell the truth (trips, cut bags,
labels from what was recorded)."""

from __future__ import annotations

import json
import pathlib
import shutil

import pytest
import yaml
from conftest import run_system
from sc_bag.analyze import analyze, load_run
from sc_bag.bag_reader import Bag

NODES = ("plant_node", "foc_node", "position_controller_node", "recorder")


def _statuses(bag: Bag) -> dict[str, list]:
    out: dict[str, list] = {}
    for _, _, array in bag.decoded(["/diagnostics"]):
        for status in array.status:
            out.setdefault(status.name, []).append(status)
    return out


# A real-time step rate and a 1 Hz wall-clock rate (make test-realtime); the figures of a lock-step run's
# diagnostics are checked in make test (test_closed_loop.py).
@pytest.mark.realtime_timing
def test_every_node_publishes_its_diagnostics_every_second_with_its_figures(tmp_path):
    result, run = run_system(tmp_path, "--deployment", "composed", "--mode", "realtime", "--duration", "3.0",
                             "--controller", "robust")
    assert result.returncode == 0, result.stdout
    statuses = _statuses(Bag(tmp_path))
    assert set(NODES) <= set(statuses), statuses.keys()
    wall = run["reports"]["plant_node"]["metrics"]["wall_time"]
    for node in NODES:
        assert len(statuses[node]) >= int(wall), (node, len(statuses[node]), wall)  # >= 1 Hz of wall time
        values = {kv.key: kv.value for kv in statuses[node][-1].values}
        assert values["state"] in ("running", "finished") and statuses[node][-1].hardware_id == "slider_crank_drive"
        if node != "recorder":
            assert any(key.endswith(" received") for key in values) and any(key.endswith(" dropped") for key in values)
    plant = {kv.key: kv.value for kv in statuses["plant_node"][-2].values}
    for key in ("fault", "fault reason", "step rate [1/s]", "peak phase current [A]", "missed deadlines",
                "/drive/pwm_command rate [1/s]"):
        assert key in plant, plant
    assert float(plant["step rate [1/s]"]) > 4000.0 and float(plant["peak phase current [A]"]) > 1.0
    foc = {kv.key: kv.value for kv in statuses["foc_node"][-2].values}
    assert foc["fault"] == "0" and "current bandwidth [Hz]" in foc
    controller = {kv.key: kv.value for kv in statuses["position_controller_node"][-2].values}
    assert controller["mode"] == "robust" and "sliding surface S [1/s]" in controller


def _drop_topic(mcap_path: pathlib.Path, topic: str) -> None:
    """Rewrite an MCAP file without the messages of ``topic``."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    kept = mcap_path.with_suffix(".kept")
    with open(mcap_path, "rb") as source, open(kept, "wb") as target:
        writer = Writer(target)
        writer.start(profile="ros2", library="test_ros_way")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in make_reader(source).iter_messages():
            if channel.topic == topic:
                continue
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                               message.sequence)
        writer.finish()
    kept.replace(mcap_path)


def _without_run_metadata(bag: pathlib.Path) -> None:
    """Rewrite a bag's metadata.yaml as a recorder given no run_metadata writes it (custom_data: closed_cleanly)."""
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    info["custom_data"] = {"closed_cleanly": info["custom_data"]["closed_cleanly"]}
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


def test_the_analysis_shows_a_trip_labels_from_the_recorded_data_and_flags_a_cut_bag(tmp_path):
    run_dir = tmp_path / "my_experiment"  # a name that says nothing of the case or the controller
    result, _ = run_system(run_dir, "--deployment", "composed", "--case", "load", "--controller", "robust",
                           "--duration", "1.0", "--param", "plant.drive_current_limit=4.0",
                           "--param", "controller.current_limit=20.0",
                           "--param", "controller.drive_current_limit=25.0")  # a controller told a wrong trip
    assert result.returncode == 3 and "TRIPPED: plant_node at " in result.stdout, result.stdout
    custom = Bag(run_dir).custom_data  # what run_system told the recorder of the run, in the bag's metadata.yaml
    assert {key: custom[key] for key in ("closed_cleanly", "case", "controller", "deployment", "mode", "duration")} \
        == {"closed_cleanly": "true", "case": "load", "controller": "robust", "deployment": "composed",
            "mode": "lockstep", "duration": "1.0"}
    assert json.loads(custom["parameters"]) == {"plant_node": {"drive_current_limit": 4.0}, "position_controller_node":
                                                {"current_limit": 20.0, "drive_current_limit": 25.0}}
    run = load_run(run_dir)
    assert run.case == "load" and run.controller == "robust"  # from the bag's metadata
    # Without it (a bag recorded without run_metadata), from the recorded data: /parameter_events and
    # /controller/state.
    plain = tmp_path / "plain"
    shutil.copytree(run_dir, plain, ignore=shutil.ignore_patterns("logs"))
    _without_run_metadata(plain)
    assert Bag(plain).custom_data == {"closed_cleanly": "true"}
    assert load_run(plain).case == "load" and load_run(plain).controller == "robust"
    # A bag that missed the plant's declarations too (one process per node: they may come before the recorder's
    # subscription is matched) names the case from the plant's first status on /diagnostics.
    missed = tmp_path / "missed_declarations"
    shutil.copytree(plain, missed)
    _drop_topic(next(missed.glob("*.mcap")), "/parameter_events")
    assert load_run(missed).case == "load" and not load_run(missed).parameter_changes
    assert len(run.faults) == 1 and run.faults[0][2] == "plant_node: power stage" and run.faults[0][1] is None
    assert "beyond the drive's limit 4 A" in run.faults[0][3]
    metrics = analyze([str(run_dir)], tmp_path / "report")
    summary = (tmp_path / "report" / "summary.md").read_text()
    assert "my_experiment (1 fault)" in summary and "plant_node: power stage tripped** from" in summary
    assert json.loads((tmp_path / "report" / "summary.json").read_text())["my_experiment"]["faults"]
    cut = tmp_path / "cut_run"
    shutil.copytree(run_dir, cut, ignore=shutil.ignore_patterns("logs"))
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    metrics = analyze([str(cut)], tmp_path / "cut_report", recover=True)
    assert metrics["cut_run"]["truncated"] and metrics["cut_run"]["duration"] < 0.9
    assert "**cut_run: the bag is cut short**" in (tmp_path / "cut_report" / "summary.md").read_text()
