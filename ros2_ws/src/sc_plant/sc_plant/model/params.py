"""Physical parameters of the plant, loaded from the package's ``config/plant.yaml``.

The YAML file is the only place the values are written; :func:`load_plant_params` reads it
for the plant node, the controllers' nominal model and the single-process reference loop.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass

import yaml

NODE_KEY = "plant_node"


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters (SI units). Field names match the ROS parameters of plant_node."""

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

    @property
    def magnet_flux(self) -> float:
        """lambda_m = Kt / (1.5 P) [V s/rad] (paper eqn 5 with id = 0)."""
        return self.torque_constant / (1.5 * self.pole_pairs)

    @property
    def slider_total_mass(self) -> float:
        """m3 plus the added load [kg]."""
        return self.slider_mass + self.load_mass

    def nominal(self) -> PlantParams:
        """The paper's nominal condition: no added load, F_E = 0 (section 3)."""
        return dataclasses.replace(self, load_mass=0.0, external_force=0.0)


PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParams))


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


def default_config_path() -> pathlib.Path:
    """Path of sc_plant's ``plant.yaml``."""
    return package_config_path("sc_plant", "plant.yaml", pathlib.Path(__file__).resolve().parents[2])


def load_cases(path: str | pathlib.Path | None = None) -> dict[str, dict[str, float]]:
    """The paper's cases (``config/cases.yaml``): case name -> plant parameter values."""
    path = pathlib.Path(path) if path is not None else default_config_path().with_name("cases.yaml")
    with open(path) as stream:
        return {name: dict(values) for name, values in yaml.safe_load(stream).items()}


def load_node_config(path: str | pathlib.Path | None = None) -> dict:
    """All ``ros__parameters`` of plant_node in ``path`` (default: :func:`default_config_path`)."""
    path = pathlib.Path(path) if path is not None else default_config_path()
    with open(path) as stream:
        data = yaml.safe_load(stream)
    return dict(data[NODE_KEY]["ros__parameters"])


def params_from_mapping(values: dict) -> PlantParams:
    """Build :class:`PlantParams` from a mapping holding at least its fields (extra keys ignored)."""
    kwargs = {name: values[name] for name in PARAM_FIELDS if name in values}
    params = PlantParams(**kwargs)
    check_params(params)
    return params


def load_plant_params(path: str | pathlib.Path | None = None, **overrides: float) -> PlantParams:
    """Load the physical parameters from ``plant.yaml``, with keyword overrides."""
    values = load_node_config(path)
    values.update(overrides)
    return params_from_mapping(values)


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
