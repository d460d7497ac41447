"""The simulated plant's parameter files: ``config/plant.yaml`` (its physics and settings) and
``config/cases.yaml`` (the paper's cases), installed or in the source tree."""

from __future__ import annotations

import pathlib

import yaml
from sc_model.params import PlantParams, params_from_mapping
from sc_runtime.config import load_node_parameters, package_config_path

NODE_NAME = "plant_node"


def default_config_path() -> pathlib.Path:
    """Path of sc_plant's ``plant.yaml``."""
    return package_config_path("sc_plant", "plant.yaml", pathlib.Path(__file__).resolve().parents[1])


def load_node_config(path: str | pathlib.Path | None = None) -> dict:
    """Every parameter of plant_node in ``path`` (default: the package's plant.yaml)."""
    return load_node_parameters(path if path is not None else default_config_path(), NODE_NAME)


def load_cases(path: str | pathlib.Path | None = None) -> dict[str, dict[str, float]]:
    """The paper's cases (``config/cases.yaml``): case name -> plant parameter values."""
    path = pathlib.Path(path) if path is not None else default_config_path().with_name("cases.yaml")
    with open(path) as stream:
        return {name: dict(values) for name, values in yaml.safe_load(stream).items()}


def load_plant_params(path: str | pathlib.Path | None = None, **overrides: float) -> PlantParams:
    """The simulated plant's physical parameters from ``plant.yaml``, with keyword overrides."""
    values = load_node_config(path)
    values.update(overrides)
    return params_from_mapping(values)
