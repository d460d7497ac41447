"""The controllers' parameter file ``config/controller.yaml`` mapped onto the pure laws (no ROS)."""

from __future__ import annotations

import pathlib

from sc_model.params import PlantParams, params_from_mapping
from sc_runtime.config import load_node_parameters, package_config_path

from sc_controller.laws.gains import FocGains, MotorModel, PositionGains, gains_from_bandwidth

CONTROLLER_KEY = "position_controller_node"
FOC_KEY = "foc_node"
NOMINAL_PREFIX = "nominal."  # the position controller's nominal model: nominal.<PlantParams field>
MOTOR_PREFIX = "motor."  # the current loop's motor model: motor.<MotorModel field>


def default_config_path() -> pathlib.Path:
    """Path of sc_controller's ``controller.yaml`` (installed, else the source tree's)."""
    return package_config_path("sc_controller", "controller.yaml", pathlib.Path(__file__).resolve().parents[1])


def load_link_config() -> dict:
    """The link's defaults, config/link.yaml (keyed ``/**``: both ends load it), with flat names (``link.latency``)."""
    path = package_config_path("sc_controller", "link.yaml", pathlib.Path(__file__).resolve().parents[1])
    return load_node_parameters(path, "/**")


def load_config(node_key: str, path: str | pathlib.Path | None = None) -> dict:
    """Every parameter of ``node_key`` in controller.yaml, with flat names (``nominal.crank_mass``)."""
    return load_node_parameters(path if path is not None else default_config_path(), node_key)


def nominal_params(values: dict) -> PlantParams:
    """The position controller's nominal model from its ``nominal.*`` parameters (no load, F_E = 0)."""
    return params_from_mapping({name[len(NOMINAL_PREFIX):]: value for name, value in values.items()
                                if name.startswith(NOMINAL_PREFIX)})


def motor_model(values: dict) -> MotorModel:
    """The current loop's motor model from its ``motor.*`` parameters."""
    fields = {name[len(MOTOR_PREFIX):]: value for name, value in values.items() if name.startswith(MOTOR_PREFIX)}
    return MotorModel(float(fields["stator_resistance"]), float(fields["d_inductance"]),
                      float(fields["q_inductance"]), float(fields["torque_constant"]), int(fields["pole_pairs"]))


def position_gains(values: dict) -> PositionGains:
    """The position controller's gains from its parameter values."""
    return PositionGains(
        str(values["mode"]), float(values["lambda_e"]), float(values["k_gain"]),
        float(values["eta_beta"]), float(values["eta_gamma"]), float(values["current_limit"]),
        float(values["mode_switch_fade"]), float(values["cascade_kp"]), float(values["cascade_kv"]),
        float(values["cascade_ki"]), bool(values["cascade_feedforward"]),
    )


def foc_gains(values: dict, motor: MotorModel) -> FocGains:
    """The current loop's gains: from ``current_bandwidth`` unless ``kp`` and ``ki`` are set (> 0)."""
    gains = gains_from_bandwidth(float(values["current_bandwidth"]), float(values["voltage_limit"]), motor)
    kp, ki = float(values.get("kp", 0.0)), float(values.get("ki", 0.0))
    if kp > 0.0:
        gains = gains._replace(kp_d=kp, kp_q=kp)
    if ki > 0.0:
        gains = gains._replace(ki_d=ki, ki_q=ki)
    return gains
