"""The ``ros2 run`` layout: each executable resolves through the ament index and starts from there."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import time

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from conftest import Probe

EXECUTABLES = [("sc_plant", "plant_node"), ("sc_controller", "foc_node"),
               ("sc_controller", "position_controller_node")]


@pytest.mark.parametrize(("package", "executable"), EXECUTABLES)
def test_executable_resolves_and_starts_from_lib(package, executable):
    # What ros2run does: <prefix of the package in the ament index>/lib/<package>/<executable>.
    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK)
    share = pathlib.Path(get_package_share_directory(package))
    assert (share / "package.xml").is_file()
    assert list((share / "config").glob("*.yaml"))  # parameters installed for --params-file
    with Probe(f"layout_probe_{executable}") as probe:
        proc = subprocess.Popen([str(path)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            deadline = time.monotonic() + 30
            while executable not in probe.node.get_node_names():
                assert proc.poll() is None, proc.communicate()[0]
                assert time.monotonic() < deadline, f"{executable} did not join the graph"
                time.sleep(0.1)
            proc.send_signal(signal.SIGINT)
            output, _ = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    assert proc.returncode == 0, output  # a clean stop on Ctrl-C
    assert "Traceback" not in output


def test_params_file_is_loadable(tmp_path):
    # The installed YAML works with --ros-args --params-file, with an override on top.
    share = pathlib.Path(get_package_share_directory("sc_controller"))
    path = pathlib.Path(get_package_prefix("sc_controller")) / "lib" / "sc_controller" / "position_controller_node"
    with Probe("params_probe") as probe:
        from rclpy.parameter import parameter_value_to_python
        from rclpy.parameter_client import AsyncParameterClient

        proc = subprocess.Popen([str(path), "--ros-args", "--params-file", str(share / "config" / "controller.yaml"),
                                 "-p", "k_gain:=0.7"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            client = AsyncParameterClient(probe.node, "position_controller_node")
            assert client.wait_for_services(timeout_sec=30)
            values = probe.call(client.get_parameters(["k_gain", "lambda_e", "mode"])).values
            assert [parameter_value_to_python(v) for v in values] == [0.7, 10.0, "adaptive"]
        finally:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)
