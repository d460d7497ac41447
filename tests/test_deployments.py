"""Deployments and layering: the composed executable through the ament index, a controller host without the
plant simulator, one clear line for every bad --param before any node starts, a node that fails at start."""

from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from conftest import Probe, call_main, run_system

SRC = pathlib.Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
CHAIN = {"plant_node", "foc_node", "position_controller_node"}


def _executable(package: str, name: str) -> pathlib.Path:
    """What ros2run runs: <prefix of the package in the ament index>/lib/<package>/<executable>."""
    return pathlib.Path(get_package_prefix(package)) / "lib" / package / name


def _wait_for_nodes(probe: Probe, names: set[str], proc: subprocess.Popen, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not names <= set(probe.node.get_node_names()):
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, f"{names - set(probe.node.get_node_names())} did not join the graph"
        time.sleep(0.1)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=20)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[0]


def test_the_composed_executable_resolves_through_the_ament_index_and_hosts_the_three_nodes():
    path = _executable("sc_system", "composed")
    assert path.is_file() and os.access(path, os.X_OK)
    files = [str(pathlib.Path(get_package_share_directory(p)) / "config" / f)
             for p, f in (("sc_plant", "plant.yaml"), ("sc_controller", "controller.yaml"))]
    with Probe("composed_probe") as probe:
        proc = subprocess.Popen([str(path), "--ros-args", "--params-file", files[0], "--params-file", files[1]],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            _wait_for_nodes(probe, CHAIN, proc)  # three nodes, one process
        finally:
            output = _stop(proc)
    assert proc.returncode == 0, output  # a clean stop on Ctrl-C
    assert "Traceback" not in output


def _without_the_plant(env: dict) -> dict:
    """The environment of a controller host: sc_plant neither importable nor in the ament index."""
    plant_prefix = get_package_prefix("sc_plant")
    keep = {k: ":".join(p for p in v.split(":") if p and not p.startswith(plant_prefix))
            for k, v in env.items() if k in ("PYTHONPATH", "AMENT_PREFIX_PATH", "PATH", "LD_LIBRARY_PATH")}
    return {**env, **keep}


def test_a_controller_host_needs_no_plant_simulator():
    for package in ("sc_controller", "sc_model", "sc_runtime"):
        xml = (SRC / package / "package.xml").read_text()
        assert "<exec_depend>sc_plant</exec_depend>" not in xml and "<depend>sc_plant</depend>" not in xml, package
        for source in (SRC / package / package).rglob("*.py"):
            assert not re.search(r"^\s*(from|import) sc_plant", source.read_text(), re.M), source
    env = _without_the_plant(os.environ.copy())
    script = ("import importlib.util, sc_controller.foc_node, sc_controller.position_controller_node; "
              "assert importlib.util.find_spec('sc_plant') is None")
    check = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert check.returncode == 0, check.stderr
    with Probe("controller_host_probe") as probe:
        procs = [subprocess.Popen([str(_executable("sc_controller", name))], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
                 for name in ("foc_node", "position_controller_node")]
        try:
            for proc in procs:
                _wait_for_nodes(probe, {"foc_node", "position_controller_node"}, proc)
        finally:
            outputs = [_stop(proc) for proc in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs


# --param NODE.NAME=VALUE -> what the one line must say (exit code 2, nothing started or written).
BAD_PARAMS = [
    ("plant.load_mass=-3", "load_mass must be >= 0, got -3.0"),
    ("plant.nonsense=1.0", "plant_node has no parameter 'nonsense'"),
    ("pump.load_mass=1.0", "NODE must be one of plant, foc, controller, link"),
    ("plant.load_mass", "is not NODE.NAME=VALUE"),
    ("plant.load_mass=heavy", "load_mass must be a double, got 'heavy'"),
    ("plant.load_mass=nan", "load_mass must be finite, got nan"),
    ("plant.external_force=.inf", "external_force must be finite, got inf"),
    ("plant.load_mass=1000.0", "load_mass must be <= 100, got 1000.0"),
    ("plant.rk4_substeps=2.5", "rk4_substeps must be an integer, got 2.5"),
    ("plant.lockstep=maybe", "lockstep must be a bool, got 'maybe'"),
    ("plant.crank_pin_radius=0.4", "crank_pin_radius (0.4 m) must be shorter than rod_length"),
    ("plant.position_loop_rate=3000.0", "must divide current_loop_rate"),
    ("foc.current_bandwidth=-5.0", "current_bandwidth must be >= 1, got -5.0"),
    ("foc.kp=fast", "kp must be a double, got 'fast'"),
    ("foc.motor.pole_pairs=0", "motor.pole_pairs must be > 0"),
    ("controller.mode=fuzzy", "mode must be one of robust, adaptive, cascade, got 'fuzzy'"),
    ("controller.lambda_e=0.0", "lambda_e must be >= 1e-06, got 0.0"),
    ("controller.k_gain=nan", "k_gain must be finite, got nan"),
    ("controller.target_position=0.9", "outside the stroke"),
    ("controller.expected_state_subscribers=-1", "expected_state_subscribers must be >= 0, got -1"),
    ("controller.nominal.rod_mass=-1.0", "rod_mass must be > 0"),
]


@pytest.mark.parametrize(("param", "reason"), BAD_PARAMS)
def test_a_bad_param_gives_one_line_and_exit_code_2_before_any_node_starts(tmp_path, param, reason):
    out = tmp_path / "run"
    result = call_main("sc_launch.cli", ["--out", str(out), "--param", param])  # run_system.py, in this process
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("run_system: ") and reason in lines[0], lines
    assert result.stdout == "" and not out.exists()  # nothing was started or written


@pytest.mark.parametrize(("package", "executable", "param", "reason"), [
    ("sc_plant", "plant_node", "load_mass:=-3.0", "plant_node: load_mass must be >= 0, got -3.0"),
    ("sc_controller", "foc_node", "current_bandwidth:=-5.0", "foc_node: "),
    ("sc_controller", "position_controller_node", "target_position:=0.9", "outside the stroke"),
])
def test_a_node_started_by_hand_with_a_bad_value_names_itself_and_the_reason(package, executable, param, reason):
    result = subprocess.run([str(_executable(package, executable)), "--ros-args", "-p", param],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = (result.stdout + result.stderr).strip().splitlines()
    assert reason in lines[-1] and "Traceback" not in result.stdout + result.stderr, lines


def test_a_node_that_dies_at_start_is_named_in_the_summary_with_its_reason(tmp_path):
    result, run = run_system(tmp_path, "--duration", "0.5", "--netns", "foc=sc_no_such_namespace")
    assert result.returncode == 1
    assert "foc_node" in result.stdout and "sc_no_such_namespace" in result.stdout, result.stdout
    assert "Traceback" not in result.stdout
