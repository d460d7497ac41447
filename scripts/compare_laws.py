"""The laws side by side, with the paper's or shipped gains and with tuned ones (study.py --tune's tuned.yaml): on the
paper's 0.1 m step in its three cases, over the default load x force map, under a +-20 % error of Kt, and tracking the
goals example; markdown tables (README.md, docs/model.md). The reference loop and the batch engine: no ROS.

    python scripts/compare_laws.py                           # the laws with their shipped gains: the step table
    python scripts/compare_laws.py --step-tuned runs/tune/step --tracking-tuned runs/tune/reciprocation
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np
import yaml
from sc_controller.goals import load_goals
from sc_controller.laws.gains import MODES
from sc_study.spec import Scenario, load_study_spec, scenario_setup
from sc_study.study import TOLERANCE, run_study
from sc_system.reference_loop import held_where_it_starts, run_reference

CASES = ("nominal", "load", "load_disturbance")
GOALS = pathlib.Path(__file__).resolve().parents[1] / "ros2_ws/src/sc_controller/config/goals_example.yaml"
MAP = {"duration": 3.0, "axes": {"plant.load_mass": {"from": 0.0, "to": 5.0, "count": 21},
                                 "plant.external_force": {"from": -10.0, "to": 10.0, "count": 21}}}
KT = {"duration": 3.0, "case": "load", "random": {"samples": 50, "seed": 1,
                                                  "plant.torque_constant": {"relative": [-0.2, 0.2]}}}


def tuned_gains(directory: pathlib.Path | None, law: str) -> dict | None:
    """controller.NAME -> value of ``directory``/<law>/tuned.yaml (a study.py --tune of several laws), or None."""
    if directory is None or not (directory / law / "tuned.yaml").is_file():
        return None
    section = yaml.safe_load((directory / law / "tuned.yaml").read_text())["/**/position_controller_node"]
    return {f"controller.{k}": v for k, v in section["ros__parameters"].items()}


def over(spec: dict, values: dict) -> list[dict]:
    """The rows (values and metrics) of every scenario of the study ``spec`` with ``values`` on top (batch engine)."""
    study = load_study_spec(spec, "compare")
    return run_study(study._replace(scenarios=[Scenario(s.index, {**s.values, **values}) for s in study.scenarios]))


def step_row(values: dict) -> list[str]:
    """Final error in each case [mm], worst overshoot [mm], worst time into the 0.5 mm band [s], peak |iq*| [A],
    map points within 0.5 mm, worst |final error| under +-20 % Kt [mm]."""
    finals, overshoots, settles, peaks = [], [], [], []
    for case in CASES:
        setup, _ = scenario_setup(Scenario(0, values), case)
        trace = run_reference(setup, 3.0)
        error = trace["slider_position"] - setup.target_position
        finals.append(f"{error[-1] * 1e3:+.3f}")
        overshoots.append(max(0.0, float(np.max(np.sign(setup.target_position - trace["slider_position"][0])
                                                 * error))) * 1e3)
        outside = np.flatnonzero(np.abs(error) > TOLERANCE)
        settles.append(np.inf if len(outside) and outside[-1] == len(error) - 1 else
                       (trace["time"][outside[-1] + 1] if len(outside) else 0.0))
        peaks.append(float(np.max(np.abs(trace["iq_ref"]))))
    within = sum(not r["tripped"] and not r["diverged"] and abs(r["final_error"]) <= TOLERANCE
                 for r in over(MAP, values))
    kt = max(abs(r["final_error"]) for r in over(KT, values)) * 1e3
    settle = "never" if not np.isfinite(max(settles)) else f"{max(settles):.2f}"
    return [*finals, f"{max(overshoots):.2f}", settle, f"{max(peaks):.2f}", f"{within}", f"{kt:.3f}"]


SENSED = {"plant.encoder_resolution": 4096, "controller.speed_filter_time_constant": 0.002}  # tune_reciprocation's


def tracking_row(values: dict) -> list[str]:
    """The goals example (a move, then two cycles of the 1 Hz reciprocation) in each case, measured as the tracking
    problem measures (:data:`SENSED`): RMS and largest tracking error over the run [mm], a trip."""
    cells = []
    for case in CASES:
        setup, _ = scenario_setup(Scenario(0, {**SENSED, **values}), case)
        setup = held_where_it_starts(setup)  # as run_system --goals: it holds until the first goal
        goals = load_goals(GOALS, setup.nominal)
        trace = run_reference(setup, 4.0, goals)
        e = trace["slider_position"] - trace["desired_position"]
        cells.append(f"{np.sqrt(np.mean(e ** 2)) * 1e3:.2f} / {np.max(np.abs(e)) * 1e3:.2f}"
                     + (" (trip)" if np.any(trace["fault"] != 0) else ""))
    return cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step-tuned", type=pathlib.Path, help="a study.py --tune of the step (its <law>/tuned.yaml)")
    parser.add_argument("--tracking-tuned", type=pathlib.Path, help="a study.py --tune of the reciprocation")
    args = parser.parse_args()
    shipped = [(law, "paper" if law != "cascade" else "shipped", {"controller.mode": law}) for law in MODES]

    def rows(directory):
        return shipped + [(law, "tuned", gains) for law in MODES if (gains := tuned_gains(directory, law))]

    print("| law | gains | final error, nominal / load / load + 5 N [mm] | worst overshoot [mm] | within 0.5 mm "
          "from [s] | peak iq* [A] | map: within 0.5 mm (of 441) | ±20 % Kt: worst error [mm] |")
    print("|---|---|---|---|---|---|---|---|")
    for law, source, values in rows(args.step_tuned):
        cells = step_row(values)
        print(f"| {law} | {source} | {' / '.join(cells[:3])} | " + " | ".join(cells[3:]) + " |")
    print()
    print("| law | gains | goals example (4096-count encoder), RMS / max tracking error [mm]: nominal | load | "
          "load + 5 N |")
    print("|---|---|---|---|---|")
    for law, source, values in rows(args.tracking_tuned):
        print(f"| {law} | {source} | " + " | ".join(tracking_row(values)) + " |")


if __name__ == "__main__":
    main()
