"""study.py --verify K: K random scenarios of a study again, as distributed lock-step runs (sc_launch.run, the
nodes over DDS), compared with the batch engine's results.

Each scenario becomes one launched run of its controller, case, duration and ``NODE.NAME=VALUE`` parameters
(= ``run_system --controller MODE --case CASE --duration D --param NODE.NAME=VALUE ...``; composed deployment:
the three nodes and the recorder in one process, every message over DDS), recorded into DIR/verify/scenario_N.
The run's final error, tracking RMS and max, peak |iq*| and final estimates (its controller's report: the
metrics of sc_model.metrics under their names in scenarios.csv) must equal the batch's to MATCH (they are the
same computation: the reference loop's, which the distributed run equals bit for bit).
"""

from __future__ import annotations

import pathlib

import numpy as np
import yaml

MATCH = 1e-9  # [m], [A]: the largest difference that counts as equal
COMPARED = ("final_error", "rms_tracking_error", "max_tracking_error", "peak_iq_ref", "final_beta_hat",
            "final_gamma_hat")  # a scenario's metrics and the run report's, by the same names
RUN_TIMEOUT = 600.0  # [s] of wall time for one scenario's run


def chosen(count: int, total: int, seed: int = 0) -> list[int]:
    """``count`` scenario indices of ``total``, drawn without repetition (seeded), in order."""
    return sorted(int(i) for i in np.random.default_rng(seed).choice(total, size=min(count, total), replace=False))


def run_options(values: dict, case: str, duration: float, directory: pathlib.Path):
    """The launcher's RunOptions for a scenario of these ``values`` (every key the spec sets: axes, draws, fixed),
    recorded into ``directory``; a motion goes into a goals file there (--goals: from the initial position at
    0 s)."""
    from sc_launch import RunOptions

    motion = {key.split(".", 1)[1]: value for key, value in values.items() if key.startswith("motion.")}
    params = [f"{key}={value!r}" for key, value in values.items()
              if key != "controller.mode" and not key.startswith("motion.")]
    chosen_mode = {"controller": str(values["controller.mode"])} if "controller.mode" in values else {}
    goals = None
    if motion.get("profile", "step") != "step":
        directory.mkdir(parents=True, exist_ok=True)
        (directory / "goals.yaml").write_text(yaml.safe_dump([{"time": 0.0, **motion}]))
        goals = str(directory / "goals.yaml")
    return RunOptions(**chosen_mode, case=case, duration=float(duration), deployment="composed", param=params,
                      goals=goals, out=str(directory), overwrite=True, timeout=RUN_TIMEOUT)


def verify(study, rows: list[dict], count: int, out: pathlib.Path) -> list[dict]:
    """Run ``count`` random scenarios of ``study`` distributed; per scenario its values, both results and whether
    they match."""
    from sc_launch import BadArgumentError, run
    from sc_launch.result import EXIT_BAD_ARGUMENT

    results = []
    for index in chosen(count, len(rows)):
        row, values = rows[index], study.scenarios[index].values
        entry = {"scenario": index, "values": values}
        try:
            result = run(run_options(values, study.case, study.duration, out / "verify" / f"scenario_{index}"))
        except BadArgumentError as error:
            results.append({**entry, "exit_code": EXIT_BAD_ARGUMENT, "match": False, "output": [str(error)]})
            continue
        entry["exit_code"] = result.exit_code
        metrics = result.reports.get("position_controller_node", {}).get("metrics", {})
        if result.exit_code in (0, 3) and metrics:
            entry["differences"] = {name: abs(float(row[name]) - metrics[name]) for name in COMPARED}
            entry["match"] = max(entry["differences"].values()) <= MATCH
        else:
            entry["match"] = False
            entry["output"] = result.failures[-1:]
        results.append(entry)
    return results


def markdown(results: list[dict]) -> list[str]:
    """The report's section on the cross-check."""
    lines = ["", f"Cross-check on the distributed system (`--verify {len(results)}`): each scenario again as a "
             "lock-step run of the nodes over DDS (sc_launch, composed).", "",
             "| scenario | values | largest difference (final error, tracking RMS and max, peak iq*, final estimates) "
             "| match |",
             "|---|---|---|---|"]
    for r in results:
        largest = max(r["differences"].values()) if "differences" in r else float("nan")
        values = ", ".join(f"{k}={v}" for k, v in r["values"].items())
        lines.append(f"| {r['scenario']} | {values} | {largest:.2e} | {'yes' if r['match'] else 'NO'} |")
    return lines
