"""The controllers' own models of the plant default to the simulated plant's nominal values."""

from sc_controller.config import CONTROLLER_KEY, FOC_KEY, load_config, motor_model, nominal_params
from sc_model.params import nominal
from sc_plant.config import load_node_config, load_plant_params


def test_the_nominal_model_defaults_to_the_plant_without_load():
    assert nominal_params(load_config(CONTROLLER_KEY)) == nominal(load_plant_params())


def test_the_current_loops_motor_model_defaults_to_the_plants_motor():
    plant, motor = load_plant_params(), motor_model(load_config(FOC_KEY))
    assert motor._asdict() == {name: getattr(plant, name) for name in motor._fields}


def test_the_controllers_drive_limit_is_the_power_stages_trip():
    assert load_config(CONTROLLER_KEY)["drive_current_limit"] == load_node_config()["drive_current_limit"]
