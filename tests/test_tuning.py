"""A tuned parameter file (study.py --tune's tuned.yaml) on the distributed system: run_system --params-file makes
the run the study judged, to the reference loop's 1e-9 rad."""

from __future__ import annotations

import numpy as np
import yaml
from conftest import run_system
from sc_bag.bag_reader import Bag
from sc_model.timing import seconds
from sc_runtime.cdr import decode_joint_state
from sc_study.batch import TRACE, simulate, times
from sc_study.spec import Scenario, scenario_setup
from sc_study.study import main

TUNE = """mode: cascade
gains:
  controller.cascade_kp: {low: 1.0, high: 40.0, log: true}
  controller.cascade_ki: {low: 0.1, high: 100.0, log: true}
scenarios: {duration: 1.0, case: load}
objective: {metric: final_error, aggregate: max}
constraints: {tripped: false, peak_iq_ref: {max: 7.9}}
search: {generations: 2, population: 4, seed: 3}
"""


def test_a_tuned_parameter_file_runs_distributed_as_its_study_scenario(tmp_path):
    spec = tmp_path / "tune.yaml"
    spec.write_text(TUNE)
    assert main(["--tune", str(spec), "--out", str(tmp_path / "tuned")]) == 0
    tuned = tmp_path / "tuned" / "tuned.yaml"
    gains = yaml.safe_load(tuned.read_text())["/**/position_controller_node"]["ros__parameters"]
    result, run = run_system(tmp_path / "run", "--params-file", str(tuned), "--case", "load", "--duration", "1.0",
                             "--deployment", "composed")
    assert result.returncode == 0, result.stdout
    assert "run: cascade controller, case load" in result.stdout  # the file's mode, over --controller's default
    joints = np.array([(seconds(stamp), *positions) for stamp, _, positions, _ in
                       (decode_joint_state(m.data) for m in Bag(tmp_path / "run").raw(["/joint_states"]))])
    values = {f"controller.{name}": value for name, value in gains.items()}
    setup, goals = scenario_setup(Scenario(0, values), "load")
    trace = simulate([setup], 1.0, [goals])[0]
    np.testing.assert_array_equal(joints[:, 0], times(setup.schedule, 1.0))
    assert np.max(np.abs(joints[:, 1] - trace[:, TRACE.index("crank_angle")])) <= 1e-9
    final = run["reports"]["position_controller_node"]["metrics"]["final_error"]
    after = (tmp_path / "tuned" / "after" / "scenarios.csv").read_text().splitlines()[1].split(",")
    assert abs(final - float(after[1])) <= 1e-9  # the study's final error of the scenario [m]
