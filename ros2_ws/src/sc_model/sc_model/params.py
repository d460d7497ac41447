"""Physical parameters of the drive and mechanism (no ROS, no files).

The values live in YAML files of the packages that use them: the simulated plant's in
sc_plant's ``config/plant.yaml``, the controllers' nominal model in sc_controller's
``config/controller.yaml``. This module holds their type, the checks of physical meaning and
the mapping from parameter values.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class PlantParams(NamedTuple):
    """Physical parameters (SI units). Field names match the ROS parameters of plant_node.

    A NamedTuple so that the compiled kernels take it as it is; ``p._replace(load_mass=1.4)``
    gives a changed copy.
    """

    crank_mass: float  # m1 [kg]
    rod_mass: float  # m2 [kg]
    slider_mass: float  # m3 [kg]
    rod_length: float  # l [m]
    slider_offset: float  # l' [m]
    crank_disc_radius: float  # R [m]
    crank_pin_radius: float  # r [m]
    friction_coefficient: float  # mu [-]
    friction_velocity: float  # v_eps [m/s]
    gravity: float  # g [m/s^2]
    gear_ratio: float  # n [-]
    torque_constant: float  # Kt [N m/A]
    rotor_inertia: float  # Jm [kg m^2]
    rotor_damping: float  # Bm [N m s/rad]
    pole_pairs: int  # P [-]
    stator_resistance: float  # Rs [ohm]
    d_inductance: float  # Ld [H]
    q_inductance: float  # Lq [H]
    dc_bus_voltage: float  # Vdc [V]
    load_mass: float = 0.0  # added slider mass [kg]
    external_force: float = 0.0  # F_E [N]


def nominal(p: PlantParams) -> PlantParams:
    """The paper's nominal condition of ``p``: no added load, F_E = 0 (section 3)."""
    return p._replace(load_mass=0.0, external_force=0.0)


PARAM_FIELDS = PlantParams._fields


def params_from_mapping(values: dict) -> PlantParams:
    """Build :class:`PlantParams` from a mapping holding at least its fields (extra keys ignored); checked."""
    kwargs = {name: float(values[name]) for name in PARAM_FIELDS if name in values}
    if "pole_pairs" in kwargs:  # an integer: one type per field, so the compiled kernels see one signature
        if not (math.isfinite(kwargs["pole_pairs"]) and kwargs["pole_pairs"] == int(kwargs["pole_pairs"])):
            raise ValueError(f"pole_pairs must be a whole number, got {values['pole_pairs']}")
        kwargs["pole_pairs"] = int(kwargs["pole_pairs"])
    params = PlantParams(**kwargs)
    check_params(params)
    return params


def check_params(p: PlantParams) -> None:
    """Raise ValueError naming the first parameter that is not physically meaningful."""
    for name in PARAM_FIELDS:
        value = getattr(p, name)
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
    positive = (
        "crank_mass", "rod_mass", "slider_mass", "rod_length", "crank_disc_radius", "crank_pin_radius",
        "friction_velocity", "gear_ratio", "torque_constant", "rotor_inertia", "pole_pairs",
        "stator_resistance", "d_inductance", "q_inductance", "dc_bus_voltage",
    )
    for name in positive:
        if getattr(p, name) <= 0:
            raise ValueError(f"{name} must be > 0, got {getattr(p, name)}")
    for name in ("friction_coefficient", "rotor_damping", "gravity", "load_mass", "slider_offset"):
        if getattr(p, name) < 0:
            raise ValueError(f"{name} must be >= 0, got {getattr(p, name)}")
    if p.crank_pin_radius >= p.rod_length:
        raise ValueError(
            f"crank_pin_radius ({p.crank_pin_radius} m) must be shorter than rod_length ({p.rod_length} m)"
        )
