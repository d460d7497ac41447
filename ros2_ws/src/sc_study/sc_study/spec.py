"""A study's spec (YAML) and its scenarios.

    duration: 3.0                 # [s] of each scenario (default 3.0)
    case: nominal                 # the paper's case the scenarios start from (sc_plant cases.yaml)
    axes:                         # a grid: every combination, in this order
      controller.mode: [robust, adaptive]
      plant.load_mass: {from: 0.0, to: 5.0, count: 21}
    random:                       # seeded Monte Carlo: `samples` draws at every grid point
      samples: 10
      seed: 1
      plant.torque_constant: {relative: [-0.2, 0.2]}   # the base value times 1 + U(-0.2, 0.2)
      plant.friction_coefficient: {uniform: [0.0, 0.5]}
    fixed:                        # one value for every scenario
      controller.k_gain: 0.8
      motion.profile: point_to_point   # the motion (default: step, the paper's); from the initial position at 0 s
      motion.target_position: 0.4425   # [m] (reciprocate: the far end)
      motion.duration: 1.0             # [s] (reciprocate: one period)

Keys are NODE.NAME of a node parameter (NODE: plant, controller, foc), link.NAME of the controller's link (both its
ends, sc_model.link: link.latency, link.outage_starts, ...) or motion.NAME (profile, target_position,
duration, cycles: a MoveSlider goal, planned and checked by the controller's goal schedule); a plant.X of the physics
changes the real plant only, so against the controller's nominal.* it is a model mismatch. Every value
is checked as the node checks it. :class:`SpecError` is one line naming the key and the reason.
"""

from __future__ import annotations

import itertools
import math
import pathlib
from typing import NamedTuple

import numpy as np

NODES = ("plant", "controller", "foc", "link", "motion")  # "link": the controller's link (both its ends, one value);
# "motion": what the slider is asked to do (not a node)
PROFILES = ("step", "point_to_point", "reciprocate")
TOP_KEYS = ("duration", "case", "axes", "random", "fixed", "events")
DISTRIBUTIONS = ("uniform", "normal", "relative")


class SpecError(Exception):
    """A spec that cannot be run: str() is one line naming the key and the reason."""


class Scenario(NamedTuple):
    """One scenario: its index in the study and its parameter values (key -> value)."""

    index: int
    values: dict


class Study(NamedTuple):
    """A spec, resolved."""

    duration: float
    case: str
    keys: tuple[str, ...]  # the varied keys: grid axes, then random ones
    scenarios: list[Scenario]
    spec: dict
    events: tuple = ()  # scripted events every scenario runs with (sc_system.events; on the reference loop)


def motion_table() -> tuple[dict, object]:
    """The motion's keys as a parameter table: the paper's step (to controller.target_position) by default, else a
    MoveSlider goal from the initial position at t = 0 (sc_interfaces/action/MoveSlider.action)."""
    from sc_runtime.parameters import Spec

    specs = [Spec("profile", "step", "the paper's step, or a MoveSlider profile", choices=PROFILES),
             Spec("target_position", 0.4425, "where to go; reciprocate: the far end [m]", low=-10.0, high=10.0),
             Spec("duration", 0.5, "of the move; reciprocate: one period [s]", low=0.0, high=600.0),
             Spec("cycles", 1, "reciprocate: how many (0: for the whole run)", low=0, high=10**6)]
    return {spec.name: spec for spec in specs}, lambda values: None  # checked when planned (scenario_setup)


def study_tables() -> dict:
    """The tables of the keys a spec may set: the three nodes' parameters and the motion's."""
    from sc_system.parameters import node_parameter_tables

    return {**node_parameter_tables(), "motion": motion_table()}


def _split(key: str, tables: dict, where: str) -> tuple[str, str]:
    node, _, name = str(key).partition(".")
    if node not in NODES or not name:
        raise SpecError(f"{where}: {key!r} is not NODE.NAME with NODE one of {', '.join(NODES)}")
    if node in ("foc", "controller") and name.startswith("link."):
        raise SpecError(f"{where}: {key!r}: the link has two ends, set it once as {name!r}")
    if name not in tables[node][0]:
        raise SpecError(f"{where}: {key!r}: {node} has no parameter {name!r}")
    return node, name


def _checked(key: str, value, tables: dict, where: str):
    from sc_runtime.parameters import check_value

    node, name = _split(key, tables, where)
    spec = tables[node][0][name]
    if spec.type is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    reason = check_value(spec, value)
    if reason:
        raise SpecError(f"{where}: {key} {reason}")
    return value


def _axis(key: str, raw, tables: dict) -> list:
    where = f"axes.{key}"
    if isinstance(raw, dict):
        if set(raw) != {"from", "to", "count"}:
            raise SpecError(f"{where}: a list of values or {{from, to, count}}, got keys {sorted(raw)}")
        count = raw["count"]
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SpecError(f"{where}: count must be an integer >= 1, got {count!r}")
        ends = [_checked(key, raw[end], tables, where) for end in ("from", "to")]
        if not all(isinstance(v, float) for v in ends):
            raise SpecError(f"{where}: from/to need a parameter of real values")
        values = [float(v) for v in np.linspace(ends[0], ends[1], count)]
    elif isinstance(raw, list):
        values = raw
    else:
        raise SpecError(f"{where}: a list of values or {{from, to, count}}, got {raw!r}")
    if not values:
        raise SpecError(f"{where}: the axis is empty")
    return [_checked(key, v, tables, where) for v in values]


def _distribution(key: str, raw, tables: dict, base: float):
    """A function of a numpy Generator drawing one value of ``key``."""
    where = f"random.{key}"
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in DISTRIBUTIONS:
        raise SpecError(f"{where}: one of {{uniform: [low, high]}}, {{normal: [mean, sd]}}, "
                        f"{{relative: [low, high]}}, got {raw!r}")
    kind, bounds = next(iter(raw.items()))
    if (not isinstance(bounds, list) or len(bounds) != 2
            or not all(isinstance(b, int | float) and not isinstance(b, bool) and math.isfinite(b) for b in bounds)):
        raise SpecError(f"{where}: {kind} takes two finite numbers, got {bounds!r}")
    a, b = float(bounds[0]), float(bounds[1])
    if (kind != "normal" and a > b) or (kind == "normal" and b < 0.0):
        raise SpecError(f"{where}: {kind} [{a:g}, {b:g}] is empty")
    if not isinstance(base, float):
        raise SpecError(f"{where}: {key} is not a real-valued parameter")
    if kind == "uniform":
        for bound in (a, b):
            _checked(key, bound, tables, where)
        return lambda rng: float(rng.uniform(a, b))
    if kind == "normal":
        return lambda rng: float(rng.normal(a, b))
    for bound in (a, b):
        _checked(key, base * (1.0 + bound), tables, where)
    return lambda rng: float(base * (1.0 + rng.uniform(a, b)))


def base_values(case: str, tables: dict) -> dict[str, object]:
    """NODE.NAME -> the value a scenario of ``case`` has when the spec does not set it."""
    from sc_plant.config import load_cases

    values = {f"{node}.{name}": spec.default for node, (specs, _) in tables.items() for name, spec in specs.items()}
    values.update({f"plant.{name}": value for name, value in load_cases()[case].items()})
    return values


def read_spec(path: str | pathlib.Path, keys: tuple[str, ...]) -> dict:
    """The mapping of the YAML spec file at ``path`` (``keys``: the top-level keys it may have, named when it is not a
    mapping); SpecError with one line when it cannot be read, is not YAML or not a mapping."""
    from sc_runtime.cli import read_yaml

    try:
        spec = read_yaml(path)
    except ValueError as error:
        raise SpecError(str(error)) from None
    if not isinstance(spec, dict):
        raise SpecError(f"{path}: a mapping expected ({', '.join(keys)})")
    return spec


def load_study(path: str | pathlib.Path) -> Study:
    """The study of the spec file at ``path``; SpecError with one line when it cannot be run."""
    return _study(read_spec(path, TOP_KEYS))


def load_study_spec(spec: dict, where: str) -> Study:
    """The study of a spec held inside another file at key ``where`` (a tuning problem's scenarios); its
    SpecError names the key under ``where``."""
    try:
        return _study(spec)
    except SpecError as error:
        raise SpecError(f"{where}.{error}") from None


def _study(spec: dict) -> Study:
    from sc_plant.config import load_cases

    unknown = sorted(set(spec) - set(TOP_KEYS))
    if unknown:
        raise SpecError(f"{unknown[0]}: unknown key (one of {', '.join(TOP_KEYS)})")
    duration = spec.get("duration", 3.0)
    if isinstance(duration, bool) or not isinstance(duration, int | float) or not 0.0 < duration <= 600.0:
        raise SpecError(f"duration: a number of seconds in (0, 600], got {duration!r}")
    case = spec.get("case", "nominal")
    if case not in load_cases():
        raise SpecError(f"case: one of {', '.join(load_cases())}, got {case!r}")
    tables = study_tables()
    base = base_values(case, tables)
    for section in ("axes", "random", "fixed"):
        if not isinstance(spec.get(section, {}), dict):
            raise SpecError(f"{section}: a mapping of NODE.NAME keys expected, got {spec[section]!r}")
    axes = {key: _axis(key, raw, tables) for key, raw in spec.get("axes", {}).items()}
    fixed = {key: _checked(key, value, tables, f"fixed.{key}") for key, value in spec.get("fixed", {}).items()}
    random_spec = dict(spec.get("random", {}))
    samples, seed = random_spec.pop("samples", 1 if random_spec else 0), random_spec.pop("seed", 0)
    if random_spec and (not isinstance(samples, int) or isinstance(samples, bool) or samples < 1):
        raise SpecError(f"random.samples: an integer >= 1, got {samples!r}")
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise SpecError(f"random.seed: an integer, got {seed!r}")
    draws = {}
    for key, raw in random_spec.items():
        _split(key, tables, f"random.{key}")
        draws[key] = _distribution(key, raw, tables, base[key])
    for key in (*axes, *draws):
        if key in fixed or (key in axes and key in draws):
            raise SpecError(f"{key}: set in more than one of axes, random, fixed")
    rng = np.random.default_rng(seed)
    scenarios = []
    for point in itertools.product(*axes.values()):
        for _ in range(samples if draws else 1):
            values = {**fixed, **dict(zip(axes, point, strict=True))}
            values.update({key: draw(rng) for key, draw in draws.items()})
            scenarios.append(Scenario(len(scenarios), values))
    events = ()
    if "events" in spec:
        from sc_system.events import load_events
        from sc_system.parameters import node_parameter_tables

        try:
            events = tuple(load_events(str(spec["events"]), node_parameter_tables()))
        except ValueError as error:
            raise SpecError(f"events: {error}") from None
    return Study(float(duration), case, (*axes, *draws), scenarios, spec, events)


def scenario_setup(scenario: Scenario, case: str, tables: dict | None = None, base: dict | None = None):
    """(the reference loop's Setup of a scenario (sc_system.reference_loop.make_setup), its MoveSlider goals: none
    for the paper's step), every node's whole setting checked as the node checks it and the motion planned as
    the controller plans it (SpecError naming the scenario when it is not usable). ``tables``, ``base``: the
    tables of :func:`study_tables` and :func:`base_values`, when the caller has them."""
    from sc_system.parameters import couple
    from sc_system.reference_loop import held_where_it_starts, make_setup

    tables = study_tables() if tables is None else tables
    base = base_values(case, tables) if base is None else base
    overrides: dict[str, dict] = {node: {} for node in NODES}
    for key, value in scenario.values.items():
        node, name = key.split(".", 1)
        overrides[node][name] = value
    couple(overrides, lambda node, name: base[f"{node}.{name}"])  # one trip for the run, as the launcher's
    for node, (specs, check) in tables.items():
        values = {name: base[f"{node}.{name}"] for name in specs}
        values.update(overrides[node])
        try:
            check(values)
        except ValueError as error:
            raise SpecError(f"scenario {scenario.index} ({scenario.values}): {node}: {error}") from None
    mode = overrides["controller"].pop("mode", base["controller.mode"])
    motion = {name: overrides["motion"].get(name, base[f"motion.{name}"]) for name in tables["motion"][0]}
    setup = make_setup(mode, case, overrides["plant"], overrides["controller"], overrides["foc"], overrides["link"])
    if motion["profile"] == "step":
        return setup, ()
    from sc_controller.goals import Goal

    from sc_study.batch import setpoints

    setup = held_where_it_starts(setup)
    goals = (Goal(motion["profile"], motion["target_position"], motion["duration"], motion["cycles"], 0.0, 0.0),)
    try:
        setpoints(setup, goals, 0.0)  # planned and checked (the stroke, the predicted peak current)
    except ValueError as error:
        raise SpecError(f"scenario {scenario.index} ({scenario.values}): motion: {error}") from None
    return setup, goals
