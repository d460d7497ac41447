"""The parameter tables of the system's three nodes, for the tools that check a setting before anything runs
(the launcher sc_launch, the studies), and the values one node takes from another's."""

from __future__ import annotations

from collections.abc import Callable


def node_parameter_tables() -> dict[str, tuple[dict, Callable[[dict], None]]]:
    """NODE -> (name -> Spec, check of a whole setting), for plant, foc and controller (no node started)."""
    from sc_controller.parameters import check_controller, check_foc, controller_specs, foc_specs
    from sc_plant.parameters import check_parameters, parameter_specs
    from sc_runtime.parameters import COMMON_SPECS, specs_by_name

    return {"plant": (specs_by_name([*parameter_specs(), *COMMON_SPECS]), check_parameters),
            "foc": (specs_by_name([*foc_specs(), *COMMON_SPECS]), check_foc),
            "controller": (specs_by_name([*controller_specs(), *COMMON_SPECS]), check_controller)}


# (node, parameter) -> (node, parameter) it takes its value from, unless given: one value for the run.
COUPLED = {("controller", "drive_current_limit"): ("plant", "drive_current_limit")}


def couple(settings: dict[str, dict[str, object]], default: Callable[[str, str], object]) -> None:
    """Complete ``settings`` (NODE -> name -> value, what a run sets beyond the defaults; plant and controller
    at least) with the values of :data:`COUPLED` they do not give: the controller's drive_current_limit [A] is
    the plant's (set, else ``default("plant", "drive_current_limit")``), so that its current_limit stays below
    the power stage's trip of this run."""
    for (node, name), (source, source_name) in COUPLED.items():
        settings[node].setdefault(name, settings[source].get(source_name, default(source, source_name)))
