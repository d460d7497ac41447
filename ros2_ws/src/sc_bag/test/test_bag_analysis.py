"""Analysis metrics on a synthetic bag with closed-form answers; figures read back; bad input; labels from the bag's
metadata (the recorder's run_metadata), else from the recorded data."""

from __future__ import annotations

import json
import math
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from ament_index_python.packages import get_package_prefix
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
from rclpy.serialization import serialize_message
from sc_bag.analyze import analyze, load_run
from sc_bag.bag_reader import Bag, BagError
from sc_bag.bag_writer import BagWriter, qos_dict
from sc_bag.msgdef import message_definition
from sc_bag.run_metadata import parse_run_metadata
from sc_interfaces.msg import ControllerState
from sc_model.metrics import step_metrics
from sc_runtime.messages import to_stamp

TAU = 0.2  # time constant of the synthetic first-order step [s]
TAU_S = 0.15  # decay of the synthetic S [s]
X0, DX = 0.3431, 0.0994  # slider start and step [m]
DTHETA = 1.048  # crank-angle step [rad]
IQ0 = 5.0  # initial iq* [A]
T_END, DT = 3.0, 0.001
QOS = [qos_dict("keep_last", 1000, "reliable", "transient_local")]


def _write_synthetic_bag(directory: pathlib.Path, chunk_size: int = 1 << 20, custom_data: dict | None = None,
                         switch_at: int | None = None, plant_declares: dict | None = None) -> pathlib.Path:
    """A 3 s first-order step of the adaptive controller (robust from sample ``switch_at`` on), with ``custom_data``
    in its metadata and the plant's declarations of ``plant_declares`` on /parameter_events."""
    writer = BagWriter(directory, "zstd", chunk_size, custom_data=custom_data)
    writer.add_topic("/controller/state", "sc_interfaces/msg/ControllerState",
                     message_definition("sc_interfaces/msg/ControllerState"), QOS)
    writer.add_topic("/parameter_events", "rcl_interfaces/msg/ParameterEvent",
                     message_definition("rcl_interfaces/msg/ParameterEvent"), QOS)
    for k in range(round(T_END / DT) + 1):
        t_ns = k * 1_000_000
        t = t_ns * 1e-9
        decay = math.exp(-t / TAU)
        msg = ControllerState()
        msg.header.stamp = to_stamp(t_ns)
        msg.mode = "robust" if switch_at is not None and k >= switch_at else "adaptive"
        msg.target_position = X0 + DX
        msg.slider_position = X0 + DX * (1.0 - decay)
        msg.target_crank_angle = 5.76
        msg.crank_angle = 5.76 - DTHETA * decay
        msg.error = -DTHETA * decay
        msg.sliding_surface = -10.48 * math.exp(-t / TAU_S)
        msg.iq_ref = IQ0 * decay
        msg.beta_hat, msg.gamma_hat = -0.25, -0.1
        writer.write("/controller/state", t_ns, serialize_message(msg))
        if k == 0 and plant_declares:
            event = ParameterEvent(node="/plant_node")
            event.new_parameters = [Parameter(name=name, value=ParameterValue(type=3, double_value=value))
                                    for name, value in plant_declares.items()]
            writer.write("/parameter_events", t_ns, serialize_message(event))
        if k == 1000:
            event = ParameterEvent(node="/position_controller_node")
            event.changed_parameters = [Parameter(name="k_gain", value=ParameterValue(type=3, double_value=0.8))]
            writer.write("/parameter_events", t_ns, serialize_message(event))
    writer.close()
    return directory


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return _write_synthetic_bag(tmp_path_factory.mktemp("bags") / "adaptive_synthetic")


def test_metrics_match_the_closed_form_first_order_step(synthetic, tmp_path):
    m = analyze([str(synthetic)], tmp_path)["adaptive_synthetic"]
    assert m["rise_time"] == pytest.approx(TAU * math.log(9), abs=1e-4)  # 10 % -> 90 %
    assert m["settling_time"] == pytest.approx(TAU * math.log(50), abs=DT)  # 2 % band, to the sample
    assert m["overshoot_percent"] == 0.0
    assert m["iae"] == pytest.approx(DTHETA * TAU * (1 - math.exp(-T_END / TAU)), rel=1e-5)
    assert m["ise"] == pytest.approx(DTHETA**2 * TAU / 2 * (1 - math.exp(-2 * T_END / TAU)), rel=1e-5)
    assert m["peak_iq_ref"] == pytest.approx(IQ0)
    rms = math.sqrt(IQ0**2 * TAU / (2 * T_END) * (1 - math.exp(-2 * T_END / TAU)))
    assert m["rms_iq_ref"] == pytest.approx(rms, rel=5e-3)  # mean of the samples vs the integral
    assert m["sliding_surface_settle_time"] == pytest.approx(TAU_S * math.log(100), abs=DT)
    assert m["final_error"] == pytest.approx(-DX * math.exp(-T_END / TAU), abs=1e-12)
    assert m["final_beta_hat"] == -0.25 and m["final_gamma_hat"] == -0.1
    assert m["parameter_changes"] == 1
    assert (tmp_path / "summary.md").read_text().count("adaptive_synthetic") == 1


def test_overshoot_of_an_underdamped_step():
    t = np.linspace(0, 10, 10001)
    zeta, wn = 0.3, 2.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = step_metrics(t, y, 1.0)
    assert m["overshoot_percent"] == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)),
                                                   rel=1e-4)


def test_figures_are_written_and_not_blank(synthetic, tmp_path):
    import matplotlib.image

    shutil.copytree(synthetic, tmp_path / "robust_synthetic")
    analyze([str(synthetic), str(tmp_path / "robust_synthetic")], tmp_path / "report")
    for name in ("adaptive_synthetic.png", "robust_synthetic.png", "case_synthetic.png"):
        image = matplotlib.image.imread(tmp_path / "report" / name)
        height, width = image.shape[:2]
        assert height >= 600 and width >= 500
        gray = image[..., :3].mean(axis=2)
        assert (gray < 0.5).mean() > 0.005  # lines and text, not an empty canvas
        assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50  # more than a flat fill


def _tool(name: str) -> str:
    return str(pathlib.Path(get_package_prefix("sc_bag")) / "lib" / "sc_bag" / name)


def _bad(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=60)


def test_bad_input_gives_one_line_and_exit_code_2(synthetic, tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "garbage.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 10)
    cut = tmp_path / "cut"
    shutil.copytree(synthetic, cut)
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    no_topics = tmp_path / "no_topics"
    BagWriter(no_topics).close()
    cases = {
        str(tmp_path / "missing"): "no such file or directory",
        str(tmp_path / "empty"): "not a bag",
        str(tmp_path / "garbage.mcap"): "truncated or corrupt",
        str(cut): "truncated or corrupt",
        str(no_topics): "no /controller/state messages",
    }
    for path, expected in cases.items():
        for tool in ("analyze", "play"):
            args = [_tool(tool), path] + (["--out", str(tmp_path / "out")] if tool == "analyze" else ["--rate", "0"])
            result = _bad(*args)
            assert result.returncode == 2, (tool, path, result.stderr)
            if tool == "play" and path == str(no_topics):
                expected_here = "no messages"
            else:
                expected_here = expected
            lines = result.stderr.strip().splitlines()
            assert len(lines) == 1 and expected_here in lines[0], (tool, path, result.stderr)
            assert "Traceback" not in result.stderr + result.stdout


def test_recover_reads_a_cut_short_file_up_to_its_last_chunk(tmp_path):
    bag = _write_synthetic_bag(tmp_path / "adaptive_small_chunks", chunk_size=4096)
    mcap = next(bag.glob("*.mcap"))
    full = sum(1 for _ in Bag(bag).raw(["/controller/state"]))
    mcap.write_bytes(mcap.read_bytes()[: int(mcap.stat().st_size * 0.6)])
    with pytest.raises(BagError, match="--recover"):
        Bag(bag)
    recovered = Bag(bag, recover=True)
    stamps = [m.log_time for m in recovered.raw(["/controller/state"])]
    assert recovered.truncated
    assert 0.4 * full < len(stamps) < full  # everything before the cut, in order
    assert stamps == sorted(stamps) and stamps[0] == 0
    result = _bad(_tool("analyze"), str(bag), "--recover", "--out", str(tmp_path / "report"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "report" / "adaptive_small_chunks.png").is_file()


def test_labels_come_from_the_bags_metadata_when_it_has_them(tmp_path):
    """The recorder's run_metadata in custom_data names the case and the starting controller; a mode change in
    /controller/state is still shown as one; parameters that change the case's load or force name the case they
    make."""
    metadata = parse_run_metadata(json.dumps({"case": "load_disturbance", "controller": "adaptive",
                                              "deployment": "composed", "mode": "lockstep", "duration": 3.0,
                                              "parameters": {"position_controller_node": {"k_gain": 0.8}}}))
    assert metadata["duration"] == "3.0" and json.loads(metadata["parameters"]) == {
        "position_controller_node": {"k_gain": 0.8}}
    bag = _write_synthetic_bag(tmp_path / "adaptive_synthetic", custom_data=metadata, switch_at=1500)
    assert Bag(bag).custom_data == {"closed_cleanly": "true", **metadata}
    run = load_run(bag)
    assert run.case == "load_disturbance" and run.controller == "adaptive -> robust at 1.500 s"
    m = analyze([str(bag)], tmp_path / "report")["adaptive_synthetic"]
    assert (m["case"], m["mode"]) == ("load_disturbance", "adaptive -> robust at 1.500 s")
    nominal_loaded = parse_run_metadata('{"case": "nominal", "parameters": {"plant_node": {"load_mass": 1.4}}}')
    assert load_run(_write_synthetic_bag(tmp_path / "a", custom_data=nominal_loaded)).case == "load"
    unknown = parse_run_metadata("{case: bench, parameters: '{\"plant_node\": {\"load_mass\": 2.0}}'}")  # YAML
    assert load_run(_write_synthetic_bag(tmp_path / "b", custom_data=unknown)).case == "bench, load_mass=2"
    started_robust = parse_run_metadata('{"controller": "robust"}')  # the first sample's mode differs: a change
    assert load_run(_write_synthetic_bag(tmp_path / "c", custom_data=started_robust)).controller == \
        "robust -> adaptive at 0.000 s"


def test_without_metadata_the_labels_come_from_the_recorded_data_else_the_directory(synthetic, tmp_path):
    """A bag without run_metadata (nodes started by hand, ros2 bag record): the controller from /controller/state,
    the case from the plant's declared load and force, else from the directory's name."""
    assert Bag(synthetic).custom_data == {"closed_cleanly": "true"}
    run = load_run(synthetic)
    assert (run.case, run.controller) == ("synthetic", "adaptive")  # the directory's name, adaptive_synthetic
    declared = _write_synthetic_bag(tmp_path / "adaptive_synthetic", switch_at=2000,
                                    plant_declares={"load_mass": 1.4, "external_force": 5.0})
    run = load_run(declared)
    assert (run.case, run.controller) == ("load_disturbance", "adaptive -> robust at 2.000 s")


@pytest.mark.parametrize(("value", "reason"), [
    ("[1, 2]", "run_metadata must be a mapping of names to values (JSON or YAML), got '[1, 2]'"),
    ("a run", "run_metadata must be a mapping of names to values"),
    ("{case: load", "run_metadata is neither JSON nor YAML (expected ',' or '}', but got '<stream end>' at line 1"),
    ('{"case": null}', "run_metadata: case has no value"),
    ("{1: load}", "run_metadata: the key 1 is not a name"),
    ('{"closed_cleanly": "true"}', "run_metadata: closed_cleanly is the bag writer's own entry"),
    ("{when: 2024-01-01}", "run_metadata: when's value datetime.date(2024, 1, 1) is not a string, number"),
])
def test_a_malformed_run_metadata_is_refused_in_one_line(value, reason):
    with pytest.raises(ValueError) as refused:
        parse_run_metadata(value)
    assert reason in str(refused.value) and "\n" not in str(refused.value)


def test_the_bag_writer_takes_strings_only_into_custom_data(tmp_path):
    assert parse_run_metadata("") == parse_run_metadata("  ") == {}
    with pytest.raises(ValueError, match="custom_data maps strings to strings"):
        BagWriter(tmp_path / "bag", custom_data={"duration": 3.0})
