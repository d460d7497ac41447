"""The names a run is chosen by, from their YAML: the controllers (the modes of position_controller_node's
``mode`` parameter, its default from sc_controller's controller.yaml) and the paper's cases (sc_plant's
cases.yaml, in the file's order; the first is the default)."""

from __future__ import annotations

import functools
from collections.abc import Callable


@functools.cache
def node_parameter_tables() -> dict[str, tuple[dict, Callable[[dict], None]]]:
    """NODE -> (name -> Spec, check of a whole setting), for plant, foc and controller (sc_system.parameters),
    read once per process (the callers never change them)."""
    from sc_system.parameters import node_parameter_tables as tables

    return tables()


def controllers() -> tuple[str, ...]:
    """The controllers a run may use: the choices of position_controller_node's ``mode`` parameter."""
    return tuple(node_parameter_tables()["controller"][0]["mode"].choices)


def default_controller() -> str:
    """The controller of a run that names none: ``mode`` in controller.yaml."""
    return str(node_parameter_tables()["controller"][0]["mode"].default)


@functools.cache
def cases() -> tuple[str, ...]:
    """The paper's cases, as cases.yaml lists them."""
    from sc_plant.config import load_cases

    return tuple(load_cases())


def default_case() -> str:
    """The case of a run that names none: the first of cases.yaml (the paper's nominal plant)."""
    return cases()[0]
