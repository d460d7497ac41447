"""The parameters of position_controller_node and foc_node: specs (defaults from config/controller.yaml)
and the checks of a whole setting. Pure (no node): the nodes declare from these specs, and
run_system refuses a bad ``--param`` with the same reason before any node starts.
"""

from __future__ import annotations

import math

from sc_model.inverse_kinematics import crank_angle_for_slider
from sc_model.link_params import PREFIX as LINK_PREFIX
from sc_model.link_params import LinkParams, check_link, link_from_mapping, link_specs_table
from sc_runtime.parameters import Spec, specs_from_file

from sc_controller.config import (
    CONTROLLER_KEY,
    FOC_KEY,
    MOTOR_PREFIX,
    NOMINAL_PREFIX,
    load_config,
    load_link_config,
    motor_model,
    nominal_params,
)
from sc_controller.laws.gains import MODES

# Changeable while running: name -> (description, low, high).
CONTROLLER_RUNTIME = {
    "lambda_e": ("lambda_e of S = de/dt + lambda_e e, eqn 30 [1/s]", 1e-6, 1e4),
    "k_gain": ("K of the -K S term, eqn 38 [A s/rad]", 0.0, 1e3),
    "eta_beta": ("adaptation gain of beta_hat, eqn 48", 0.0, 1e6),
    "eta_gamma": ("adaptation gain of gamma_hat, eqn 49", 0.0, 1e6),
    "target_position": ("slider target X* [m]", -10.0, 10.0),
    "current_limit": ("|iq*| limit of the drive [A], below drive_current_limit", 1e-3, 100.0),
    "mode_switch_fade": ("a change of mode fades in over this time: no step in iq* [s]", 0.0, 10.0),
    "cascade_kp": ("the cascade's position gain: omega* = d theta_d/dt + kp (theta_d - theta) [1/s]", 0.0, 1e4),
    "cascade_kv": ("the cascade's speed-loop proportional gain [A s/rad]", 0.0, 1e3),
    "cascade_ki": ("the cascade's speed-loop integral gain [A/rad]", 0.0, 1e5),
    "cascade_feedforward": ("the cascade adds the trajectory's current through the nominal model", None, None),
    "latency_compensation": ("the law acts on the state predicted for when its command applies (the nominal model "
                             "over the link's known latency, sc_controller.laws.predictor)", None, None),
    "latency_compensation_scale": ("the latency the predictor assumes, as a multiple of the link's known one", 0.0,
                                   10.0),
}
CONTROLLER_SETTINGS = {
    "drive_current_limit": ("the power stage's over-current trip [A]: current_limit stays below it", 1e-3, None),
    "branch_angle": ("a crank angle on the half-turn of the motion (eqn 83's branch) until the first sample [rad]",
                     None, None),
    "lockstep": ("answer every sample (false: real time, newest sample only)", None, None),
    "expected_command_subscribers": ("subscribers of /drive/current_command to wait for", 0, None),
    "expected_state_subscribers": ("subscribers of /controller/state to wait for", 0, None),
    "speed_filter_time_constant": ("crank speed from the measured angle by a filtered difference, its time "
                                   "constant [s]; 0 = the joint's measured velocity", 0.0, 10.0),
    "scheduled_parameters": ("scripted changes: a JSON list of [time [s], {name: value}] (run_system --events)",
                             None, None),
}
FOC_RUNTIME = {
    "current_bandwidth": ("closed-loop current bandwidth [Hz]; PI gains by pole-zero cancellation", 1.0, 2500.0),
    "kp": ("PI proportional gain [V/A]; 0 = from current_bandwidth", 0.0, 1000.0),
    "ki": ("PI integral gain [V/(A s)]; 0 = from current_bandwidth", 0.0, 1.0e6),
    "voltage_limit": ("|v_dq| limit [V]; the inverter's Vdc/sqrt(3) also applies", 0.1, 1000.0),
}
FOC_SETTINGS = {
    "lockstep": ("wait for current commands at position ticks (false: real time)", None, None),
    "command_timeout": ("lock-step wait for a current command [s]", 1e-3, None),
    "command_watchdog": ("no current command due for this long -> iq* ramps to zero, latched [s]", 1e-6, None),
    "ramp_rate": ("ramp of iq* to zero after a command timeout [A/s]", 1e-3, None),
    "expected_pwm_subscribers": ("subscribers of /drive/pwm_command to wait for", 0, None),
    "command_publisher_node": ("the node whose current commands are accepted", None, None),
    "autostart": ("configure and activate at start (false: the lifecycle transitions are driven)", None, None),
    "scheduled_parameters": ("scripted changes: a JSON list of [time [s], {name: value}] (run_system --events)",
                             None, None),
}
MODEL_TEXT = "of the controller's own model of the plant (read-only; see config/controller.yaml)"


def _specs(defaults: dict, runtime: dict, settings: dict, model_prefix: str) -> list[Spec]:
    def other(name: str, default) -> Spec | None:
        if name.startswith(model_prefix):
            return Spec(name, default, f"{name[len(model_prefix):]} {MODEL_TEXT}", True)
        if name == "mode":
            return Spec(name, str(default), "the law: robust (eqn 38), adaptive (eqn 42) or cascade (P-PI with "
                        "feed-forward)", choices=MODES)
        return None

    return specs_from_file(defaults, runtime, settings, "controller.yaml", other)


def link_specs() -> list[Spec]:
    """The link's parameters (``link.*``, defaults from config/link.yaml, changeable while running), which both its
    ends declare: foc_node and position_controller_node (sc_model.link)."""
    defaults = load_link_config()
    table = link_specs_table()
    specs = []
    for name, default in zip(LinkParams._fields, LinkParams(), strict=True):
        text, low, high = table[name]
        value = defaults.get(LINK_PREFIX + name, default)
        value = tuple(float(v) for v in value) if isinstance(default, tuple) else type(default)(value)
        specs.append(Spec(LINK_PREFIX + name, value, text, False, low, high))
    unknown = set(defaults) - {spec.name for spec in specs}
    if unknown:
        raise ValueError(f"link.yaml: {', '.join(sorted(unknown))} is not a parameter")
    return specs


LINK_RUNTIME = tuple(LINK_PREFIX + name for name in LinkParams._fields)


def controller_specs(defaults: dict | None = None) -> list[Spec]:
    """Every parameter position_controller_node declares (defaults from controller.yaml and link.yaml)."""
    return [*_specs(load_config(CONTROLLER_KEY) if defaults is None else defaults, CONTROLLER_RUNTIME,
                    CONTROLLER_SETTINGS, NOMINAL_PREFIX), *link_specs()]


def foc_specs(defaults: dict | None = None) -> list[Spec]:
    """Every parameter foc_node declares (defaults from controller.yaml and link.yaml)."""
    return [*_specs(load_config(FOC_KEY) if defaults is None else defaults, FOC_RUNTIME, FOC_SETTINGS, MOTOR_PREFIX),
            *link_specs()]


def check_link_setting(values: dict) -> None:
    """Raise ValueError naming the parameter when the ``link.*`` among ``values`` are not a link."""
    check_link(link_from_mapping(values))


def check_controller(values: dict) -> None:
    """Raise ValueError with the reason when ``values`` are not a usable position-controller setting."""
    if values["mode"] not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {values['mode']!r}")
    for name in CONTROLLER_RUNTIME:
        if not math.isfinite(values[name]):
            raise ValueError(f"{name} must be finite, got {values[name]}")
    if values["lambda_e"] <= 0.0:
        raise ValueError(f"lambda_e must be > 0 (S must be a stable surface), got {values['lambda_e']}")
    if values["current_limit"] <= 0.0:
        raise ValueError(f"current_limit must be > 0, got {values['current_limit']}")
    if values["current_limit"] >= values["drive_current_limit"]:
        raise ValueError(f"current_limit must be below the drive's over-current trip drive_current_limit "
                         f"{values['drive_current_limit']:g} A, got {values['current_limit']}")
    crank_angle_for_slider(values["target_position"], nominal_params(values), values["branch_angle"])  # reachable?
    check_link_setting(values)


def check_foc(values: dict) -> None:
    """Raise ValueError with the reason when ``values`` are not a usable current-loop setting."""
    motor = motor_model(values)
    for name in ("stator_resistance", "d_inductance", "q_inductance", "torque_constant", "pole_pairs"):
        if not getattr(motor, name) > 0:
            raise ValueError(f"motor.{name} must be > 0, got {getattr(motor, name)}")
    check_link_setting(values)
