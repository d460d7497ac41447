"""The parameter tables of the system's three nodes, for the tools that check a setting before anything runs
(run_system.py, the studies)."""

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
