"""Tuning gains as a study (study.py --tune): the same seed gives the same gains in-process and on a cluster, the
search improves on the shipped gains, a search with no feasible candidate says so, bad specs are refused."""

import json
import pathlib

import pytest
import yaml
from sc_study.study import main
from sc_study.tune import aggregate, judge
from sc_study.tune_spec import load_tunings

SMALL = """mode: cascade
gains:
  controller.cascade_kp: {low: 1.0, high: 40.0, log: true}
  controller.cascade_kv: {low: 0.2, high: 10.0, log: true}
scenarios:
  duration: 1.0
  axes:
    plant.load_mass: [0.0, 5.0]
objective: {metric: final_error, aggregate: max}
constraints:
  tripped: false
  diverged: false
  peak_iq_ref: {max: 7.9}
search: {generations: 3, population: 4, seed: 5}
"""


def _tune(tmp_path: pathlib.Path, name: str, text: str = SMALL, *extra: str) -> tuple[int, pathlib.Path]:
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text)
    out = tmp_path / name
    return main(["--tune", str(spec), "--out", str(out), *extra]), out


def test_the_same_seed_gives_the_same_gains_in_process_and_on_a_local_cluster(tmp_path):
    code, first = _tune(tmp_path, "first")
    assert code == 0
    assert _tune(tmp_path, "again")[0] == 0
    assert _tune(tmp_path, "cluster", SMALL, "--workers", "2")[0] == 0
    tuned = (first / "tuned.yaml").read_text()
    assert tuned == (tmp_path / "again" / "tuned.yaml").read_text() == (tmp_path / "cluster" / "tuned.yaml").read_text()
    gains = yaml.safe_load(tuned)["/**/position_controller_node"]["ros__parameters"]
    assert gains["mode"] == "cascade" and set(gains) == {"mode", "cascade_kp", "cascade_kv"}
    assert 1.0 <= gains["cascade_kp"] <= 40.0 and 0.2 <= gains["cascade_kv"] <= 10.0
    summary = json.loads((first / "summary.json").read_text())
    assert summary["tuned"]["feasible"] and summary["tuned"]["objective"] <= summary["shipped"]["objective"]
    assert summary["evaluated"] == 12 and summary["generations"] == 3
    history = (first / "generations.csv").read_text().splitlines()
    assert len(history) == 4 and history[0].startswith("generation,candidates,feasible,generation_best,best_so_far")
    for part in ("objective.png", "summary.md", "before/scenarios.csv", "after/scenarios.csv"):
        assert (first / part).is_file(), part
    after = (first / "after" / "scenarios.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in after[1:]] == ["0", "1"]  # the scenarios of the spec, in its order
    assert max(abs(float(line.split(",")[2])) for line in after[1:]) == pytest.approx(summary["tuned"]["objective"])


def test_a_search_in_which_no_candidate_meets_the_constraints_says_so_and_exits_3(tmp_path, capsys):
    text = SMALL.replace("peak_iq_ref: {max: 7.9}", "peak_iq_ref: {max: 0.1}")
    text = text.replace("generations: 3", "generations: 1")
    code, out = _tune(tmp_path, "none", text)
    assert code == 3
    err = capsys.readouterr().err
    assert "NO candidate met the constraints" in err and "peak_iq_ref" in err
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["tuned"]["feasible"] and (out / "tuned.yaml").read_text().count("NOT meeting") == 1


def test_several_laws_are_tuned_in_turn_and_compared(tmp_path):
    spec = yaml.safe_load(SMALL)
    spec["mode"] = ["robust", "cascade"]
    spec["gains"] = {"robust": {"controller.k_gain": {"low": 0.1, "high": 5.0, "log": True}},
                     "cascade": spec["gains"]}
    spec["search"] = {"generations": 1, "population": 3, "seed": 2}
    code, out = _tune(tmp_path, "laws", yaml.safe_dump(spec))
    assert code == 0
    robust = yaml.safe_load((out / "robust" / "tuned.yaml").read_text())["/**/position_controller_node"]
    assert robust["ros__parameters"]["mode"] == "robust" and set(robust["ros__parameters"]) == {"mode", "k_gain"}
    assert (out / "cascade" / "tuned.yaml").is_file()
    table = (out / "summary.md").read_text()
    assert "| [robust](robust/summary.md) | k_gain " in table and "| [cascade](cascade/summary.md) | " in table


BAD = [
    ("mode: [robust, cascade]", "gains: with a list of laws, a mapping of each law (robust, cascade)"),
    ("gains:\n  controller.cascade_kq: {low: 1.0, high: 2.0}", "gains.controller.cascade_kq"),
    ("gains:\n  controller.cascade_kp: {low: 2.0, high: 1.0}", "gains.controller.cascade_kp: the bounds"),
    ("gains:\n  controller.cascade_kp: {low: 0.0, high: 1.0, log: true}", "log needs low > 0"),
    ("objective: {metric: final_errr, aggregate: max}", "objective.metric: no metric 'final_errr'"),
    ("objective: {metric: final_error, aggregate: worst}", "objective.aggregate"),
    ("constraints:\n  peak_iqref: {max: 8.0}", "constraints.peak_iqref: no metric"),
    ("constraints:\n  tripped: true", "constraints.tripped: false"),
    ("search: {generations: 0}", "search.generations"),
    ("scenarios:\n  axes:\n    plant.load_mas: [0.0]", "scenarios.axes.plant.load_mas"),
    ("scenarios:\n  axes:\n    controller.cascade_kp: [1.0]", "scenarios: controller.cascade_kp is tuned"),
    ("mode: fuzzy", "mode"),
]


@pytest.mark.parametrize(("change", "reason"), BAD, ids=[r for _, r in BAD])
def test_a_bad_tuning_spec_gives_one_line_naming_the_key_exit_2_and_writes_nothing(tmp_path, capsys, change, reason):
    spec = yaml.safe_load(SMALL)
    spec.update(yaml.safe_load(change))
    code, out = _tune(tmp_path, "bad", yaml.safe_dump(spec))
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and reason in lines[0], lines
    assert not out.exists()


def test_the_objective_and_the_constraints_of_a_candidate():
    import numpy as np

    assert aggregate(np.array([1.0, 3.0, 2.0]), "max") == 3.0
    assert aggregate(np.array([1.0, 3.0, 2.0]), "mean") == 2.0
    assert aggregate(np.array([1.0, 2.0, 3.0, 4.0]), "p50") == 3.0  # the higher of the two middle ones
    assert aggregate(np.array([1.0, np.nan]), "mean") == np.inf  # a scenario without a figure is the worst
    tuning = load_tunings(_spec_file(SMALL), ("final_error", "peak_iq_ref"))[0]
    rows = [{"final_error": -2e-3, "peak_iq_ref": 5.0, "tripped": False, "diverged": False},
            {"final_error": 1e-3, "peak_iq_ref": 9.0, "tripped": True, "diverged": False}]
    judged = judge(tuning, {}, rows)
    assert judged.objective == 2e-3 and not judged.feasible
    assert judged.misses == pytest.approx(1 + (9.0 - 7.9) / 7.9)
    assert judged.reasons == ["tripped in 1 of 2 scenarios", "peak_iq_ref 9 beyond (-inf, 7.9] in 1 of 2 scenarios"]
    assert judge(tuning, {}, rows[:1]).feasible and judge(tuning, {}, rows[:1]).fitness == 2e-3


def _spec_file(text: str) -> pathlib.Path:
    import tempfile

    path = pathlib.Path(tempfile.mkdtemp()) / "spec.yaml"
    path.write_text(text)
    return path
