"""The parameter tables of the system's three nodes, for the tools that check a setting before anything runs
(the launcher sc_launch, the studies), and the values one node takes from another's."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace


def node_parameter_tables() -> dict[str, tuple[dict, Callable[[dict], None]]]:
    """NODE -> (name -> Spec, check of a whole setting), for plant, foc and controller (no node started), and the
    group ``link``: the controller's link (sc_model.link), whose parameters both its ends (foc and controller)
    hold as ``link.NAME``: a run or a study sets them once, as ``link.NAME``, for both."""
    from sc_controller.parameters import (
        check_controller,
        check_foc,
        check_link_setting,
        controller_specs,
        foc_specs,
        link_specs,
    )
    from sc_plant.parameters import check_parameters, parameter_specs
    from sc_runtime.parameters import COMMON_SPECS, specs_by_name

    link = {spec.name[len(LINK_PREFIX):]: replace(spec, name=spec.name[len(LINK_PREFIX):]) for spec in link_specs()}
    return {"plant": (specs_by_name([*parameter_specs(), *COMMON_SPECS]), check_parameters),
            "foc": (specs_by_name([*foc_specs(), *COMMON_SPECS]), check_foc),
            "controller": (specs_by_name([*controller_specs(), *COMMON_SPECS]), check_controller),
            "link": (link, lambda values: check_link_setting({LINK_PREFIX + k: v for k, v in values.items()}))}


LINK_PREFIX = "link."
LINK_ENDS = ("foc", "controller")  # the nodes that hold the link's parameters


def link_to_ends(settings: dict[str, dict[str, object]]) -> None:
    """Move the group ``link`` of ``settings`` (NODE -> name -> value) onto both ends of the link, as
    ``link.NAME``; ValueError when the two ends were given different values of one."""
    for name, value in settings.pop("link", {}).items():
        for node in LINK_ENDS:
            settings.setdefault(node, {})[LINK_PREFIX + name] = value
    names = {name for node in LINK_ENDS for name in settings.get(node, {}) if name.startswith(LINK_PREFIX)}
    for name in sorted(names):
        values = [settings.get(node, {}).get(name) for node in LINK_ENDS]
        if values[0] != values[1]:
            raise ValueError(f"{name} must be the same on foc_node and position_controller_node (both ends of the "
                             f"link), got {values[0]!r} and {values[1]!r}: set it once as {name}=VALUE")


# (node, parameter) -> (node, parameter) it takes its value from, unless given: one value for the run.
COUPLED = {("controller", "drive_current_limit"): ("plant", "drive_current_limit")}


def couple(settings: dict[str, dict[str, object]], default: Callable[[str, str], object]) -> None:
    """Complete ``settings`` (NODE -> name -> value, what a run sets beyond the defaults; plant and controller
    at least) with the values of :data:`COUPLED` they do not give: the controller's drive_current_limit [A] is
    the plant's (set, else ``default("plant", "drive_current_limit")``), so that its current_limit stays below
    the power stage's trip of this run."""
    for (node, name), (source, source_name) in COUPLED.items():
        settings[node].setdefault(name, settings[source].get(source_name, default(source, source_name)))
