"""study.py --verify: random scenarios of a study again on the distributed system (run_system.py, lock-step,
the nodes over DDS) equal the batch engine's results."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT

STUDY = ROOT / "launch_scripts" / "study.py"


def test_three_random_scenarios_of_a_study_match_the_distributed_system(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("duration: 1.0\naxes:\n  controller.mode: [robust, adaptive]\n  plant.load_mass: [0.0, 2.5]\n"
                    "random:\n  samples: 2\n  seed: 5\n  plant.torque_constant: {relative: [-0.2, 0.2]}\n"
                    "  plant.external_force: {uniform: [-5.0, 5.0]}\n")
    done = subprocess.run([sys.executable, str(STUDY), str(spec), "--out", str(tmp_path / "out"), "--verify", "3"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "verify: 3 of 3 scenarios equal on the distributed system" in done.stdout
    checked = json.loads((tmp_path / "out" / "summary.json").read_text())["verify"]
    assert len(checked) == 3 and all(c["match"] and c["exit_code"] == 0 for c in checked)
    assert all(max(c["differences"].values()) <= 1e-9 for c in checked)
    assert len({c["scenario"] for c in checked}) == 3
    for c in checked:  # each was a recorded distributed run of that scenario's values
        run = json.loads((tmp_path / "out" / "verify" / f"scenario_{c['scenario']}" / "run.json").read_text())
        assert run["parameters"]["plant"]["torque_constant"] == c["values"]["plant.torque_constant"]
        assert run["parameters"]["controller"]["mode"] == c["values"]["controller.mode"]
    assert "Cross-check on the distributed system" in (tmp_path / "out" / "summary.md").read_text()
