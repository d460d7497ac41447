"""run_system.py's CPU placement options: what --pin chooses, and one clear line for a bad --cpus; the installed
``ros2 run sc_launch run_system`` is the same command line."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest
from conftest import RUN_SYSTEM, call_main
from sc_launch.deployment import pinned_cpus


@pytest.mark.parametrize(("available", "chain", "recorder"), [
    ({0, 1}, {0}, {1}),
    ({2, 3, 5}, {2}, {3, 5}),
    ({4}, {4}, {4}),  # one CPU: everything shares it
])
def test_pin_puts_the_chain_on_one_cpu_and_the_recorder_on_the_others(available, chain, recorder):
    cpus = pinned_cpus(available)
    assert cpus == {"plant": chain, "foc": chain, "controller": chain, "composed": chain, "drive": chain,
                    "recorder": recorder}


@pytest.mark.parametrize(("value", "message"), [
    ("plant=99", "CPU(s) [99] not available"),
    ("plant=x", "CPUs are integers"),
    ("pump=0", "is not NODE=CPU[,CPU...] with NODE one of"),
    ("plant", "is not NODE=CPU[,CPU...]"),
])
def test_a_bad_cpus_option_gives_one_line_and_starts_nothing(tmp_path, value, message):
    out = tmp_path / "run"
    result = call_main("sc_launch.cli", ["--cpus", value, "--out", str(out)])  # run_system.py, in this process
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"run_system: --cpus {value!r}") and message in lines[0]
    assert not out.exists()  # nothing was started or written


def test_ros2_run_sc_launch_run_system_is_the_same_command_line(tmp_path):
    from ament_index_python.packages import get_package_prefix

    installed = str(pathlib.Path(get_package_prefix("sc_launch")) / "lib" / "sc_launch" / "run_system")
    outputs = []
    for command in ([installed], [sys.executable, str(RUN_SYSTEM)]):
        for argv in (["--help"], ["--duration", "0", "--out", str(tmp_path / "run")]):
            done = subprocess.run([*command, *argv], capture_output=True, text=True, timeout=60)
            outputs.append((done.returncode, done.stdout, done.stderr))
    assert outputs[:2] == outputs[2:]
    (help_code, help_text, _), (code, _, error) = outputs[:2]
    assert help_code == 0 and "--controller {robust,adaptive,cascade}" in help_text and "--listen TOPIC" in help_text
    assert code == 2 and error == "run_system: --duration must be a finite number > 0, got 0.0\n"
    assert not (tmp_path / "run").exists()
