"""study.py --verify K: K random scenarios of a study again, as distributed lock-step runs (run_system.py, the
nodes over DDS), compared with the batch engine's results.

Each scenario becomes one ``run_system.py --controller MODE --case CASE --duration D --param NODE.NAME=VALUE
...`` run (composed deployment: the three nodes and the recorder in one process, every message over DDS),
recorded into DIR/verify/scenario_N. The run's final error, tracking RMS and max, peak |iq*| and final
estimates (its controller's report: the metrics of sc_model.metrics under their names in scenarios.csv) must
equal the batch's to MATCH (they are the same computation: the reference loop's, which the distributed run
equals bit for bit).
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import yaml

MATCH = 1e-9  # [m], [A]: the largest difference that counts as equal
COMPARED = ("final_error", "rms_tracking_error", "max_tracking_error", "peak_iq_ref", "final_beta_hat",
            "final_gamma_hat")  # a scenario's metrics and the run report's, by the same names


def chosen(count: int, total: int, seed: int = 0) -> list[int]:
    """``count`` scenario indices of ``total``, drawn without repetition (seeded), in order."""
    return sorted(int(i) for i in np.random.default_rng(seed).choice(total, size=min(count, total), replace=False))


def run_arguments(values: dict, case: str, duration: float, directory: pathlib.Path) -> list[str]:
    """run_system.py's arguments for a scenario of these ``values`` (every key the spec sets: axes, draws, fixed);
    a motion goes into a goals file in ``directory`` (run_system.py --goals: from the initial position at 0 s)."""
    args = ["--controller", str(values.get("controller.mode", "adaptive")), "--case", case, "--duration",
            repr(float(duration)), "--deployment", "composed"]
    motion = {key.split(".", 1)[1]: value for key, value in values.items() if key.startswith("motion.")}
    for key, value in values.items():
        if key != "controller.mode" and not key.startswith("motion."):
            args += ["--param", f"{key}={value!r}"]
    if motion.get("profile", "step") != "step":
        directory.mkdir(parents=True, exist_ok=True)
        goal = {"time": 0.0, **motion}
        (directory / "goals.yaml").write_text(yaml.safe_dump([goal]))
        args += ["--goals", str(directory / "goals.yaml")]
    return args


def verify(study, rows: list[dict], count: int, out: pathlib.Path, run_system: pathlib.Path) -> list[dict]:
    """Run ``count`` random scenarios of ``study`` distributed; per scenario its values, both results and whether
    they match."""
    results = []
    for index in chosen(count, len(rows)):
        row, values = rows[index], study.scenarios[index].values
        directory = out / "verify" / f"scenario_{index}"
        command = [sys.executable, str(run_system), *run_arguments(values, study.case, study.duration, directory),
                   "--out", str(directory), "--overwrite"]
        done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
        entry = {"scenario": index, "values": values, "exit_code": done.returncode}
        report = directory / "run.json"
        if done.returncode in (0, 3) and report.exists():
            metrics = json.loads(report.read_text())["reports"]["position_controller_node"]["metrics"]
            entry["differences"] = {name: abs(float(row[name]) - metrics[name]) for name in COMPARED}
            entry["match"] = max(entry["differences"].values()) <= MATCH
        else:
            entry["match"] = False
            entry["output"] = done.stdout.strip().splitlines()[-1:] if done.stdout else []
        results.append(entry)
    return results


def markdown(results: list[dict]) -> list[str]:
    """The report's section on the cross-check."""
    lines = ["", f"Cross-check on the distributed system (`--verify {len(results)}`): each scenario again as a "
             "lock-step run of the nodes over DDS (run_system.py, composed).", "",
             "| scenario | values | largest difference (final error, tracking RMS and max, peak iq*, final estimates) "
             "| match |",
             "|---|---|---|---|"]
    for r in results:
        largest = max(r["differences"].values()) if "differences" in r else float("nan")
        values = ", ".join(f"{k}={v}" for k, v in r["values"].items())
        lines.append(f"| {r['scenario']} | {values} | {largest:.2e} | {'yes' if r['match'] else 'NO'} |")
    return lines
