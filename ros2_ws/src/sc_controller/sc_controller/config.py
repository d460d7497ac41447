"""Controller and FOC settings from ``config/controller.yaml`` mapped onto the pure laws (no ROS)."""

from __future__ import annotations

import pathlib

import yaml
from sc_plant.model.params import PlantParams, package_config_path

from sc_controller.laws.computed_torque import ComputedTorqueGains
from sc_controller.laws.foc import FocGains, gains_from_bandwidth

CONTROLLER_KEY = "position_controller_node"
FOC_KEY = "foc_node"


def default_config_path() -> pathlib.Path:
    """Path of sc_controller's ``controller.yaml`` (installed, else the source tree's)."""
    return package_config_path("sc_controller", "controller.yaml", pathlib.Path(__file__).resolve().parents[1])


def load_config(node_key: str, path: str | pathlib.Path | None = None) -> dict:
    """The ``ros__parameters`` of ``node_key`` in controller.yaml."""
    path = pathlib.Path(path) if path is not None else default_config_path()
    with open(path) as stream:
        return dict(yaml.safe_load(stream)[node_key]["ros__parameters"])


def computed_torque_gains(values: dict) -> ComputedTorqueGains:
    """The position controller's gains from its parameter values."""
    return ComputedTorqueGains(
        str(values["mode"]), float(values["lambda_e"]), float(values["k_gain"]),
        float(values["eta_beta"]), float(values["eta_gamma"]), float(values["current_limit"]),
    )


def foc_gains(values: dict, motor: PlantParams) -> FocGains:
    """The current loop's gains: from ``current_bandwidth`` unless ``kp`` and ``ki`` are set (> 0)."""
    gains = gains_from_bandwidth(float(values["current_bandwidth"]), float(values["voltage_limit"]), motor)
    kp, ki = float(values.get("kp", 0.0)), float(values.get("ki", 0.0))
    if kp > 0.0:
        gains = gains._replace(kp_d=kp, kp_q=kp)
    if ki > 0.0:
        gains = gains._replace(ki_d=ki, ki_q=ki)
    return gains
