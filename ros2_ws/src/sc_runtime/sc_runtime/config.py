"""A package's parameter file: found installed (share/<pkg>/config) or in the source tree, read flat."""

from __future__ import annotations

import pathlib

import yaml


def package_config_path(package: str, filename: str, source_package_dir: pathlib.Path) -> pathlib.Path:
    """``config/<filename>`` of ``package``: installed (share/<package>/config), else in the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = pathlib.Path(get_package_share_directory(package)) / "config" / filename
        if path.is_file():
            return path
    except (ImportError, LookupError, ValueError):
        pass
    return source_package_dir / "config" / filename


def flatten(values: dict, prefix: str = "") -> dict:
    """Nested parameter groups -> ROS parameter names with dots ({"nominal": {"m": 1}} -> {"nominal.m": 1})."""
    flat = {}
    for name, value in values.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{name}."))
        else:
            flat[f"{prefix}{name}"] = value
    return flat


def load_node_parameters(path: str | pathlib.Path, node_name: str) -> dict:
    """The ``ros__parameters`` of ``node_name`` in a ROS 2 parameter file, with flat (dotted) names
    (its section keyed ``node_name`` or ``/**/node_name``, the node in any namespace)."""
    with open(path) as stream:
        data = yaml.safe_load(stream)
    try:
        key = node_name if node_name in data else f"/**/{node_name}"
        return flatten(dict(data[key]["ros__parameters"]))
    except (KeyError, TypeError):
        raise ValueError(f"{path}: no ros__parameters for {node_name}") from None
