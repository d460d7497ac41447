"""Run one scenario of the slider-crank system as a real distributed system.

--deployment processes: one OS process per node (plant_node, foc_node, position_controller_node);
--deployment composed: the three nodes in one process (``ros2 run sc_system composed``);
--deployment drive: the drive (plant_node and foc_node, ``ros2 run sc_system composed plant_node foc_node``)
in one process, position_controller_node in its own (or on its own host: --netns controller=NS). Every
executable is resolved through the ament index exactly as ``ros2 run PKG EXE`` resolves it, and
every process loads the run's parameter file (OUT/params.yaml, a section per node). The run ends
when the plant has simulated --duration seconds; every process is then stopped cleanly (also on
Ctrl-C or when a node dies) and a one-screen summary is printed. Exit code: 0 ok, 1 a node failed,
2 a bad argument (one line, nothing started), 3 the drive tripped or a watchdog fired (the
result line says when and why), 4 a real-time run that did not hold real time (more than 1 % of its
periods late, or its end more than 50 ms behind its clock: the result line says which).
ROS_DOMAIN_ID and discovery settings come from the environment.

    ros2 run sc_launch run_system --controller adaptive --case load --duration 3 --param controller.k_gain=0.8
"""

from __future__ import annotations

import argparse
import collections
import sys

from sc_launch.errors import BadArgumentError
from sc_launch.options import RunOptions, choices
from sc_launch.result import EXIT_BAD_ARGUMENT


def build_parser() -> argparse.ArgumentParser:
    """The command line of run_system (a bad one: one line, exit code 2): RunOptions' fields, their defaults and
    choices (the controllers and cases from their YAML)."""
    from sc_runtime.cli import OneLineParser

    allowed = choices()
    defaults = RunOptions()
    parser = OneLineParser(prog="run_system", description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", choices=allowed["controller"], default=defaults.controller)
    parser.add_argument("--case", choices=allowed["case"], default=defaults.case)
    parser.add_argument("--duration", type=float, default=defaults.duration,
                        help=f"simulated seconds (default {defaults.duration})")
    parser.add_argument("--mode", choices=allowed["mode"], default=defaults.mode)
    parser.add_argument("--deployment", choices=allowed["deployment"], default=defaults.deployment,
                        help="processes: one process per node; composed: plant, FOC and controller in one")
    parser.add_argument("--out", default=defaults.out,
                        help="run directory: the bag (metadata.yaml + .mcap), logs/, params.yaml and run.json")
    parser.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    parser.add_argument("--no-record", action="store_true", help="do not record the run")
    parser.add_argument("--recorder-placement", choices=allowed["recorder_placement"],
                        default=defaults.recorder_placement,
                        help="composed deployment: the recorder in its own process or in the nodes' process "
                             "(one process per node: its own)")
    parser.add_argument("--compression", choices=allowed["compression"], default=defaults.compression,
                        help="MCAP chunk compression of the recording")
    parser.add_argument("--param", action="append", default=[], metavar="NODE.NAME=VALUE",
                        help="node parameter (NODE: plant, foc or controller); repeatable")
    parser.add_argument("--params-file", metavar="FILE.yaml",
                        help="a ROS 2 parameter file of the nodes (a section per node, as study.py --tune writes "
                             "tuned.yaml): its values win over --controller and --case, --param wins over it")
    parser.add_argument("--keep-going", action="store_true",
                        help="carry on when a node other than the plant dies (it may be restarted by hand)")
    parser.add_argument("--netns", action="append", default=[], metavar="NODE=NAMESPACE",
                        help="run NODE (plant, foc, controller, composed, recorder) in a network namespace "
                             "(see run_multihost.sh); repeatable")
    parser.add_argument("--cpus", action="append", default=[], metavar="NODE=CPU[,CPU...]",
                        help="run NODE (plant, foc, controller, composed, recorder) on these CPUs only; repeatable")
    parser.add_argument("--pin", action="store_true",
                        help="plant, FOC and controller on one CPU, the recorder on the others (--cpus overrides)")
    parser.add_argument("--timeout", type=float, default=defaults.timeout,
                        help="wall-clock limit of the whole run [s], 0 = none")
    parser.add_argument("--goals", metavar="FILE.yaml",
                        help="scripted MoveSlider goals (a list: time [s], then the goal's fields; example: "
                             "share/sc_controller/config/goals_example.yaml); the slider holds at its initial "
                             "position until the first (no file: the paper's step)")
    parser.add_argument("--events", metavar="FILE.yaml",
                        help="scripted events: parameter changes on any node and outages of the controller's link at "
                             "simulated times (a list: time [s], then set: {NODE.NAME: VALUE} or outage: SECONDS; "
                             "example: share/sc_system/config/events_example.yaml)")
    parser.add_argument("--namespace", default=defaults.namespace,
                        help="the axis's namespace (e.g. /axis1): every node, topic and the bag move into it, "
                             "so that several axes run side by side in one domain")
    parser.add_argument("--listen", action="append", default=[], metavar="TOPIC",
                        help="one more subscriber of TOPIC (e.g. /joint_states, in the axis's namespace) of the "
                             "caller's own, which its publisher waits for as for the run's; repeatable")
    return parser


def options_from_args(args: argparse.Namespace) -> RunOptions:
    """The parsed command line as RunOptions (each --listen TOPIC one more listener of TOPIC)."""
    fields = vars(args).copy()
    fields["extra_listeners"] = dict(collections.Counter(fields.pop("listen")))
    return RunOptions(**fields)


def main(argv: list[str] | None = None) -> int:
    """The command line: run one scenario, print its summary; the exit code (0, 1, 2 or 3; module docstring)."""
    from sc_launch.launcher import run
    from sc_launch.result import summary

    options = options_from_args(build_parser().parse_args(argv))
    try:
        result = run(options)
    except BadArgumentError as error:
        print(f"run_system: {error}", file=sys.stderr)
        return EXIT_BAD_ARGUMENT
    print(summary(options, result))
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main())
