"""plant_node's parameters: their specs (defaults from config/plant.yaml) and the checks of a whole setting.

Pure (no node): the node declares from these specs, and run_system refuses a bad ``--param``
with the same reason before any node starts.
"""

from __future__ import annotations

from sc_model.params import PARAM_FIELDS, params_from_mapping
from sc_model.timing import StepSchedule
from sc_runtime.parameters import Spec, specs_from_file

from sc_plant.config import load_node_config

# name: (description, low, high); changeable while running.
RUNTIME = {
    "load_mass": ("mass added to the slider [kg]", 0.0, 100.0),
    "external_force": ("external force F_E on the slider along +x [N]", -1000.0, 1000.0),
    "friction_coefficient": ("dry friction coefficient mu slider/foundation [-]", 0.0, 2.0),
}
# name: (description, low, high); read-only.
SETTINGS = {
    "crank_mass": ("m1, the crank disc [kg]", 0.0, None),
    "rod_mass": ("m2, the connecting rod [kg]", 0.0, None),
    "slider_mass": ("m3, the slider (nominal) [kg]", 0.0, None),
    "rod_length": ("l, the connecting rod [m]", 0.0, None),
    "slider_offset": ("l', pin B to the slider's mass centre [m]", 0.0, None),
    "crank_disc_radius": ("R, the crank disc [m]", 0.0, None),
    "crank_pin_radius": ("r, axis O to crank pin A [m]", 0.0, None),
    "friction_velocity": ("v_eps of the tanh regularisation of the dry friction [m/s]", 0.0, None),
    "gravity": ("g [m/s^2]", 0.0, None),
    "gear_ratio": ("n, motor turns per crank turn [-]", 0.0, None),
    "torque_constant": ("Kt [N m/A]", 0.0, None),
    "rotor_inertia": ("Jm [kg m^2]", 0.0, None),
    "rotor_damping": ("Bm [N m s/rad]", 0.0, None),
    "pole_pairs": ("P, pole pairs of the motor [-]", 1, None),
    "stator_resistance": ("Rs [ohm]", 0.0, None),
    "d_inductance": ("Ld [H]", 0.0, None),
    "q_inductance": ("Lq [H]", 0.0, None),
    "dc_bus_voltage": ("Vdc [V]", 0.0, None),
    "initial_crank_angle": ("theta(0) [rad]", None, None),
    "current_loop_rate": ("PWM / current-loop rate 1/Tc [Hz]", 1.0, 1.0e6),
    "position_loop_rate": ("/joint_states and position-controller rate [Hz]", 1.0, 1.0e6),
    "clock_rate": ("/clock publication rate [Hz]", 1.0, 1.0e6),
    "rk4_substeps": ("RK4 sub-steps per current-loop period", 1, 1000),
    "lockstep": ("true: wait for every command (deterministic); false: real time", None, None),
    "actuation_delay": ("lock-step: apply the duties answering sample k over [t_k+1, t_k+2)", None, None),
    "step_timeout": ("lock-step: wall-clock wait for a PWM command before failing [s]", 1e-3, None),
    "start_timeout": ("wall-clock wait for every subscriber before the first step, 0 = no limit [s]", 0.0, None),
    "expected_state_subscribers": ("subscribers of /drive/state to wait for before step 0", 0, None),
    "expected_joint_subscribers": ("subscribers of /joint_states to wait for before step 0", 0, None),
    "expected_clock_subscribers": ("subscribers of /clock to wait for before step 0", 0, None),
    "drive_current_limit": ("over-current trip of the power stage: peak phase current [A]", 1e-3, None),
    "pwm_watchdog": ("real time: trip when PWM commands stop for longer than this [s]", 1e-6, None),
    "pwm_publisher_node": ("/drive/pwm_command is accepted from this node's writer only", None, None),
    "duration": ("stop after this much simulated time, 0 = run until shut down [s]", 0.0, None),
    "autostart": ("configure and activate at start (false: the lifecycle transitions are driven)", None, None),
    "scheduled_parameters": ("scripted changes: a JSON list of [time [s], {name: value}] (run_system --events)",
                             None, None),
    # The sensors (sc_model.sensors; 0 = ideal).
    "encoder_resolution": ("encoder counts per crank revolution: the measured crank and electrical angles, "
                           "0 = ideal", 0, 10**9),
    "linear_scale_resolution": ("linear scale step of the measured slider position [m], 0 = ideal", 0.0, 1.0),
    "current_noise": ("standard deviation of the seeded noise on each measured phase current [A], 0 = none",
                      0.0, 100.0),
    "noise_seed": ("seed of the current noise (a run starts the generator from it)", 0, 2**31 - 3),
}


def parameter_specs(defaults: dict | None = None) -> list[Spec]:
    """Every parameter plant_node declares, with its default from plant.yaml (or ``defaults``)."""
    return specs_from_file(load_node_config() if defaults is None else defaults, RUNTIME, SETTINGS, "plant.yaml")


def check_parameters(values: dict) -> None:
    """Raise ValueError naming the parameter when the whole setting is not usable (physics, rates)."""
    missing = [name for name in PARAM_FIELDS if name not in values]
    if missing:
        raise ValueError(f"missing parameter(s) {', '.join(missing)}")
    params_from_mapping(values)
    StepSchedule(values["current_loop_rate"], values["position_loop_rate"], values["clock_rate"])
