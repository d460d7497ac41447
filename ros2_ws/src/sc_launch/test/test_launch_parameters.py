"""The parameter compiler: each node's parameters from the case, the controller and the overrides, the coupled
current limit, and the refusals (one line, before anything starts; no process started)."""

from __future__ import annotations

import pytest
from sc_launch import RunOptions
from sc_launch.errors import BadArgumentError
from sc_launch.names import node_parameter_tables
from sc_launch.options import check_options
from sc_launch.parameters import node_parameters
from sc_plant.config import load_cases

TABLES = node_parameter_tables()


def _params(tmp_path, **fields) -> dict:
    return node_parameters(RunOptions(out=str(tmp_path), **fields), TABLES)


def test_the_case_and_the_controller_set_the_plant_and_the_law(tmp_path):
    params = _params(tmp_path, controller="robust", case="load_disturbance", duration=2.0, mode="realtime")
    assert {name: params["plant"][name] for name in load_cases()["load_disturbance"]} == \
        load_cases()["load_disturbance"]
    assert params["plant"]["duration"] == 2.0 and params["controller"]["mode"] == "robust"
    assert not any(values["lockstep"] for values in params.values())
    assert params["plant"]["autostart"] is True and params["foc"]["autostart"] is True  # the drive brings itself up
    scripted = _params(tmp_path, goals="goals.yaml")  # but the launcher drives it when goals must come first
    assert scripted["plant"]["autostart"] is False and scripted["foc"]["autostart"] is False
    assert params["recorder"]["output"] == str(tmp_path.resolve())


def test_the_controller_keeps_its_current_limit_below_the_trip_of_this_run(tmp_path):
    default = TABLES["plant"][0]["drive_current_limit"].default
    assert _params(tmp_path)["controller"]["drive_current_limit"] == default
    params = _params(tmp_path, param=["plant.drive_current_limit=20.0", "controller.current_limit=15.0"])
    assert params["controller"]["drive_current_limit"] == 20.0  # coupled: 15 A is allowed below a 20 A trip
    given = _params(tmp_path, param=["plant.drive_current_limit=20.0", "controller.drive_current_limit=10.0"])
    assert given["controller"]["drive_current_limit"] == 10.0  # given: kept


def test_a_current_limit_above_the_runs_trip_is_refused(tmp_path):
    with pytest.raises(BadArgumentError, match="current_limit must be below the drive's over-current trip "
                                               "drive_current_limit 6 A"):
        _params(tmp_path, param=["plant.drive_current_limit=6.0"])


def test_goals_hold_the_slider_where_it_starts(tmp_path):
    goals = tmp_path / "goals.yaml"
    goals.write_text("- {time: 0.5, target_position: 0.4, duration: 0.5}\n")
    held = _params(tmp_path, goals=str(goals))["controller"]["target_position"]
    assert held == pytest.approx(0.3431, abs=5e-5)  # X at the initial crank angle 4.712 rad (docs/model.md)
    given = _params(tmp_path, goals=str(goals), param=["controller.target_position=0.4"])
    assert given["controller"]["target_position"] == 0.4


@pytest.mark.parametrize(("param", "reason"), [
    ("plant.load_mass=-3", "--param 'plant.load_mass=-3': load_mass must be >= 0, got -3.0"),
    ("plant.nonsense=1.0", "plant_node has no parameter 'nonsense'"),
    ("pump.load_mass=1.0", "NODE must be one of plant, foc, controller"),
    ("plant.load_mass", "is not NODE.NAME=VALUE"),
    ("plant.load_mass=heavy", "load_mass must be a double, got 'heavy'"),
    ("plant.load_mass=nan", "load_mass must be finite, got nan"),
    ("controller.mode=fuzzy", "mode must be one of robust, adaptive, cascade, got 'fuzzy'"),
    ("controller.target_position=0.9", "position_controller_node: "),
])
def test_a_bad_parameter_is_refused_with_its_reason(tmp_path, param, reason):
    with pytest.raises(BadArgumentError) as refused:
        _params(tmp_path, param=[param])
    assert reason in str(refused.value) and "\n" not in str(refused.value)


@pytest.mark.parametrize(("fields", "reason"), [
    ({"controller": "fuzzy"}, "--controller 'fuzzy': one of robust, adaptive"),
    ({"case": "heavy"}, "--case 'heavy': one of nominal, load, load_disturbance"),
    ({"deployment": "cloud"}, "--deployment 'cloud': one of processes, composed"),
    ({"duration": 0.0}, "--duration must be a finite number > 0"),
    ({"duration": "3"}, "--duration must be a finite number > 0"),
    ({"timeout": -1.0}, "--timeout must be a finite number >= 0"),
    ({"namespace": "axis1"}, "is not a ROS namespace"),
])
def test_bad_options_are_refused_before_anything_is_written(tmp_path, fields, reason):
    out = tmp_path / "run"
    with pytest.raises(BadArgumentError) as refused:
        check_options(RunOptions(out=str(out), **fields))
    assert reason in str(refused.value)
    assert not out.exists()


def test_a_directory_with_a_run_is_kept_unless_overwritten(tmp_path):
    (tmp_path / "run.json").write_text("{}")
    with pytest.raises(BadArgumentError, match="holds a run already"):
        check_options(RunOptions(out=str(tmp_path)))
    check_options(RunOptions(out=str(tmp_path), overwrite=True))
