"""The controllers and the cases a run is chosen by come from their YAML, and the command line offers them."""

from __future__ import annotations

import yaml
from sc_controller.config import CONTROLLER_KEY, load_config
from sc_launch import RunOptions
from sc_launch.cli import build_parser, options_from_args
from sc_launch.names import cases, controllers
from sc_plant.config import default_config_path


def _choices(parser, dest: str) -> tuple:
    return tuple(next(action.choices for action in parser._actions if action.dest == dest))


def test_the_cases_are_those_of_cases_yaml_in_order_the_first_the_default():
    in_file = tuple(yaml.safe_load(default_config_path().with_name("cases.yaml").read_text()))
    assert cases() == in_file
    assert RunOptions().case == in_file[0]
    assert _choices(build_parser(), "case") == in_file


def test_the_controllers_are_the_modes_of_the_controllers_mode_parameter():
    from sc_controller.parameters import controller_specs

    mode = next(spec for spec in controller_specs() if spec.name == "mode")
    assert controllers() == mode.choices
    assert RunOptions().controller == load_config(CONTROLLER_KEY)["mode"]
    assert _choices(build_parser(), "controller") == mode.choices


def test_the_command_line_gives_the_options_of_the_api():
    args = build_parser().parse_args(["--controller", "robust", "--case", "load", "--duration", "1.5",
                                      "--param", "controller.k_gain=0.8", "--listen", "/joint_states",
                                      "--listen", "/joint_states", "--listen", "/controller/state"])
    assert options_from_args(args) == RunOptions(controller="robust", case="load", duration=1.5,
                                                 param=["controller.k_gain=0.8"],
                                                 extra_listeners={"/joint_states": 2, "/controller/state": 1})
    assert options_from_args(build_parser().parse_args([])) == RunOptions()


def test_the_launcher_compiles_a_run_with_a_link_and_events_without_loading_the_compiler():
    """The start of a run loads no numba (docs/performance.md, "The start and the end of a run"): the parameter
    compiler with --param link.* and --events reads the link's numba-free parameters (sc_model.link_params)."""
    import pathlib
    import subprocess
    import sys

    from ament_index_python.packages import get_package_share_directory

    events = pathlib.Path(get_package_share_directory("sc_system")) / "config" / "events_example.yaml"
    script = ("import sys\nfrom sc_launch.options import RunOptions\n"
              "from sc_launch.names import node_parameter_tables\nfrom sc_launch.parameters import node_parameters\n"
              f"node_parameters(RunOptions(events={str(events)!r}, param=('link.latency=0.003',)), "
              "node_parameter_tables())\nprint('numba' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
