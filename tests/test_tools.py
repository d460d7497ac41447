"""Every command-line tool answers a bad argument with one line on stderr and exit code 2, and never a
traceback; only ``sc_bag`` of the project's tools is on PATH."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

import pytest
from ament_index_python.packages import get_package_prefix
from conftest import ROOT, RUN_SYSTEM, call_main
from rclpy.serialization import serialize_message
from sc_bag.bag_writer import BagWriter, qos_dict
from sc_bag.msgdef import message_definition
from sc_interfaces.msg import ControllerState
from sc_runtime.messages import to_stamp

PYTHON = sys.executable
LAUNCH = ROOT / "launch_scripts"


def _lib(package: str, name: str) -> str:
    return str(pathlib.Path(get_package_prefix(package)) / "lib" / package / name)


@pytest.fixture(scope="module")
def places(tmp_path_factory):
    """A 3 s bag, a file, a directory that is not a bag, a cut bag, a run directory that holds a bag."""
    root = tmp_path_factory.mktemp("tools")
    bag = root / "bag"
    writer = BagWriter(bag, "zstd")
    writer.add_topic("/controller/state", "sc_interfaces/msg/ControllerState",
                     message_definition("sc_interfaces/msg/ControllerState"),
                     [qos_dict("keep_last", 10, "reliable", "volatile")])
    for k in range(3001):
        msg = ControllerState(mode="robust")
        msg.header.stamp = to_stamp(k * 1_000_000)
        writer.write("/controller/state", k * 1_000_000, serialize_message(msg))
    writer.close()
    (root / "file.txt").write_text("not a bag\n")
    (root / "empty").mkdir()
    cut = root / "cut"
    shutil.copytree(bag, cut)
    mcap = next(cut.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    places = {"bag": str(bag), "file": str(root / "file.txt"), "empty": str(root / "empty"), "cut": str(cut),
              "out": str(root / "out")}
    for name, text in BAD_GOALS.items():
        (root / f"{name}.yaml").write_text(text)
        places[name] = str(root / f"{name}.yaml")
    return places


BAD_GOALS = {  # scripted goal files (run_system.py --goals, reference_loop --goals), each wrong in one way
    "goals_not_a_list": "time: 0.5\ntarget_position: 0.40\n",
    "goals_empty": "[]\n",
    "goals_unknown_key": "- {time: 0.5, target_position: 0.40, speed: 2.0}\n",
    "goals_no_time": "- {target_position: 0.40}\n",
    "goals_bad_type": "- {time: 0.5, target_position: fast}\n",
    "goals_negative_time": "- {time: -1.0, target_position: 0.40}\n",
    "goals_outside_stroke": "- {time: 0.5, target_position: 0.60}\n",
    "goals_profile": "- {time: 0.5, target_position: 0.40, profile: spiral}\n",
    "goals_no_period": "- {time: 0.5, target_position: 0.40, profile: reciprocate}\n",
    "goals_not_yaml": "- {time: 0.5, target_position: [\n",
}


RUN = [PYTHON, str(RUN_SYSTEM)]
SC_BAG = [_lib("sc_bag", "sc_bag")]
PARAM_SET = [PYTHON, str(LAUNCH / "param_set.py")]
RESET_FAULT = [PYTHON, str(LAUNCH / "reset_fault.py")]
LIFECYCLE = [PYTHON, str(LAUNCH / "lifecycle.py")]
MOVE_SLIDER = [PYTHON, str(LAUNCH / "move_slider.py")]
RECORDER = [_lib("sc_bag", "recorder"), "--ros-args"]
REFERENCE = [_lib("sc_system", "reference_loop")]

# (command, what the one line must say); {name} is a place of the fixture.
CASES = [
    (RUN + ["--duration", "-1"], "--duration must be a finite number > 0"),
    (RUN + ["--duration", "nan"], "--duration must be a finite number > 0"),
    (RUN + ["--duration", "abc"], "invalid float value"),
    (RUN + ["--controller", "fuzzy"], "invalid choice"),
    (RUN + ["--mode", "sometimes"], "invalid choice"),
    (RUN + ["--deployment", "cloud"], "invalid choice"),
    (RUN + ["--compression", "rar"], "invalid choice"),
    (RUN + ["--timeout", "-5"], "--timeout must be a finite number >= 0"),
    (RUN + ["--out", "{file}"], "is a file, not a directory"),
    (RUN + ["--out", "{bag}"], "holds a run already (bag_0.mcap, metadata.yaml): another --out, or --overwrite"),
    (RUN + ["--netns", "plant"], "is not NODE=NAMESPACE"),
    (RUN + ["--cpus", "plant=99"], "not available"),
    (RUN + ["--param", "plant.load_mass=-3"], "load_mass must be >= 0"),
    (RUN + ["--param", "controller.current_limit=15.0"], "below the drive's over-current trip"),
    (RUN + ["--param", "plant.drive_current_limit=6.0"], "current_limit must be below"),
    (RUN + ["--frobnicate"], "unrecognized arguments"),
    (SC_BAG, "usage: sc_bag "),
    (SC_BAG + ["replay", "{bag}"], "usage: sc_bag "),
    (SC_BAG + ["play"], "the following arguments are required: BAG"),
    (SC_BAG + ["play", "{empty}"], "not a bag"),
    (SC_BAG + ["play", "{file}"], "not a bag"),
    (SC_BAG + ["play", "{bag}", "--start", "5", "--end", "6"], "--start 5 s is outside the bag, which spans 0 to 3"),
    (SC_BAG + ["play", "{bag}", "--start", "2", "--end", "1"], "--end 1 s is before --start 2 s"),
    (SC_BAG + ["play", "{bag}", "--start", "-1"], "--start -1 s is outside the bag"),
    (SC_BAG + ["play", "{bag}", "--end", "nan"], "--end must be a finite number of seconds"),
    (SC_BAG + ["play", "{bag}", "--rate", "-1"], "--rate must be a finite number >= 0"),
    (SC_BAG + ["play", "{bag}", "--topics", "/nowhere"], "no messages on /nowhere"),
    (SC_BAG + ["play", "{cut}"], "truncated or corrupt"),
    (SC_BAG + ["analyze", "{bag}"], "the following arguments are required: --out"),
    (SC_BAG + ["analyze", "{empty}", "--out", "{out}"], "not a bag"),
    (SC_BAG + ["analyze", "{cut}", "--out", "{out}"], "truncated or corrupt"),
    (SC_BAG + ["analyze", "{bag}", "--out", "{file}"], "is a file, not a directory"),
    (PARAM_SET, "usage: param_set.py /NODE NAME [VALUE]"),
    (PARAM_SET + ["plant_node", "load_mass", "1.0"], "usage: param_set.py /NODE NAME [VALUE]"),
    (PARAM_SET + ["/no_such_node", "k_gain", "0.8"], "node /no_such_node not found"),
    (PARAM_SET + ["/no_such_node", "k_gain", "[1, 2]"], "is not a bool, integer, double or string value"),
    (RESET_FAULT, "usage: reset_fault.py /NODE"),
    (RESET_FAULT + ["/no_such_node"], "no service /no_such_node/reset_fault"),
    (MOVE_SLIDER, "the following arguments are required: target"),
    (MOVE_SLIDER + ["nan"], "--target must be a finite number"),
    (MOVE_SLIDER + ["0.4", "--profile", "spiral"], "invalid choice: 'spiral'"),
    (MOVE_SLIDER + ["0.4", "--cycles", "-2"], "--cycles must be >= 0"),
    (MOVE_SLIDER + ["0.4", "--node", "position_controller_node"], "is not a node's fully qualified name"),
    (MOVE_SLIDER + ["0.4", "--wait", "1", "--node", "/nobody"], "no action server /nobody/move_slider"),
    (LIFECYCLE, "the following arguments are required"),
    (LIFECYCLE + ["set", "/plant_node", "explode"], "invalid choice: 'explode'"),
    (LIFECYCLE + ["set", "plant_node", "configure"], "'plant_node' is not a node's fully qualified name"),
    (LIFECYCLE + ["get", "/no_such_node"], "no service /no_such_node/change_state"),
    (RUN + ["--namespace", "axis1"], "--namespace 'axis1' is not a ROS namespace"),
    (RUN + ["--namespace", "/1axis"], "--namespace '/1axis' is not a ROS namespace"),
    (SC_BAG + ["analyze", "{bag}", "--out", "{out}", "--namespace", "/axis9"], "no axis in namespace /axis9"),
    (RECORDER + ["-p", "compression:=rar", "-p", "output:={out}"], "compression must be one of"),
    (RECORDER + ["-p", "output:={bag}"], "holds a bag already"),
    (RECORDER + ["-p", "chunk_size:=10", "-p", "output:={out}"], "chunk_size must be >= 1024"),
    (RECORDER + ["-p", "run_metadata:=a run", "-p", "output:={out}"],
     "recorder: run_metadata must be a mapping of names to values (JSON or YAML), got 'a run'"),
    (REFERENCE + ["--duration", "0"], "--duration must be a finite number > 0"),
    (RUN + ["--out", "{out}", "--goals", "{empty}/none.yaml"], "none.yaml: cannot read it"),
    (RUN + ["--out", "{out}", "--goals", "{goals_not_a_list}"], "a list of goals expected"),
    (RUN + ["--out", "{out}", "--goals", "{goals_empty}"], "a list of goals expected"),
    (RUN + ["--out", "{out}", "--goals", "{goals_unknown_key}"], "goal 1: unknown key 'speed'"),
    (RUN + ["--out", "{out}", "--goals", "{goals_no_time}"], "goal 1: time missing"),
    (RUN + ["--out", "{out}", "--goals", "{goals_bad_type}"], "goal 1: target_position must be a number"),
    (RUN + ["--out", "{out}", "--goals", "{goals_negative_time}"], "goal 1: time must be a finite number >= 0"),
    (RUN + ["--out", "{out}", "--goals", "{goals_outside_stroke}"], "goal 1: slider position 0.6 m is outside"),
    (RUN + ["--out", "{out}", "--goals", "{goals_profile}"], "goal 1: unknown profile 'spiral'"),
    (RUN + ["--out", "{out}", "--goals", "{goals_no_period}"], "goal 1: a reciprocation needs a period"),
    (RUN + ["--out", "{out}", "--goals", "{goals_not_yaml}"], "not YAML"),
    (REFERENCE + ["--goals", "{goals_unknown_key}"], "goal 1: unknown key 'speed'"),
    (REFERENCE + ["--case", "heavy"], "invalid choice"),
]


def _case_id(command: list[str]) -> str:
    tool = command[1] if command[0] == PYTHON else command[0]
    return " ".join([pathlib.Path(tool).name, *command[2 if command[0] == PYTHON else 1:]])


# The tools whose command line is a package's main(argv): called in this process (no interpreter to start);
# test_the_packaged_tools_exit_2_as_processes holds the process's own exit code and output for each of them.
IN_PROCESS = {str(RUN_SYSTEM): "sc_launch.cli", SC_BAG[0]: "sc_bag.cli", REFERENCE[0]: "sc_system.reference_loop"}


def _run_tool(argv: list[str]) -> subprocess.CompletedProcess:
    """The tool's exit code, stdout and stderr: in this process when IN_PROCESS has it, else as a process."""
    tool, args = (argv[1], argv[2:]) if argv[0] == PYTHON else (argv[0], argv[1:])
    if tool in IN_PROCESS:
        return call_main(IN_PROCESS[tool], args)
    return subprocess.run(argv, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(("command", "reason"), CASES, ids=[_case_id(command) for command, _ in CASES])
def test_a_bad_argument_gives_one_line_and_exit_code_2(places, command, reason):
    argv = [arg.format(**places) for arg in command]
    result = _run_tool(argv)
    assert result.returncode == 2, (argv, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and reason.format(**places) in lines[0], (argv, result.stderr)
    assert "Traceback" not in result.stdout + result.stderr
    assert not pathlib.Path(places["out"]).exists() or command[0] != RUN[0]  # nothing written


@pytest.mark.parametrize(("command", "reason"), [
    (RUN + ["--duration", "-1"], "run_system: --duration must be a finite number > 0"),
    (SC_BAG + ["play", "{file}"], "not a bag"),
    (REFERENCE + ["--case", "heavy"], "reference_loop: argument --case: invalid choice"),
], ids=["run_system", "sc_bag", "reference_loop"])
def test_the_packaged_tools_exit_2_as_processes(places, command, reason):
    """What the in-process calls stand for: the tool as a process, one line on stderr, exit code 2."""
    argv = [arg.format(**places) for arg in command]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stdout == "", (argv, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and reason.format(**places) in lines[0] and "Traceback" not in result.stderr, lines


def test_only_sc_bag_of_the_project_tools_is_on_path():
    env_path = subprocess.run(["bash", "-c", f"source {ROOT / 'env.sh'} >/dev/null && echo $PATH"],
                              capture_output=True, text=True, timeout=60).stdout.strip()
    found = {name: shutil.which(name, path=env_path) for name in ("sc_bag", "play", "analyze", "recorder")}
    assert found["sc_bag"] is not None and os.access(found["sc_bag"], os.X_OK)
    lib = str(pathlib.Path(get_package_prefix("sc_bag")) / "lib")
    assert [name for name, path in found.items() if path and name != "sc_bag" and path.startswith(lib)] == []
    assert [name for name in ("play", "analyze", "recorder")
            if found[name] and str(ROOT) in os.path.realpath(found[name])] == []
