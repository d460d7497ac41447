"""The launcher of one run of the slider-crank drive: ``sc_launch.run(...)`` in Python,
``ros2 run sc_launch run_system ...`` on the command line.

    import sc_launch
    result = sc_launch.run(controller="robust", case="load", duration=1.0, out="runs/robust_load")
    result.exit_code, result.trips, result.reports["position_controller_node"]["metrics"]

(``extra_listeners={"/joint_states": 1}``: the caller subscribes to /joint_states itself, and the plant waits
for that subscriber too.)

Modules, one job each: ``names`` (the controllers and cases, from their YAML), ``options`` (RunOptions and
their checks), ``deployment`` (which node runs in which process, the start order, where each runs),
``topology`` (who subscribes to what: the subscriber counts), ``parameters`` (the parameter compiler),
``processes`` (start and stop), ``lifecycle`` (the managed drive's bring-up), ``goals`` (the scripted
MoveSlider goals), ``result`` (RunResult, run.json, the summary), ``launcher`` (one run), ``cli``.
"""

from sc_launch.errors import BadArgumentError
from sc_launch.launcher import run
from sc_launch.options import RunOptions
from sc_launch.result import RunResult

__all__ = ["BadArgumentError", "RunOptions", "RunResult", "run"]
