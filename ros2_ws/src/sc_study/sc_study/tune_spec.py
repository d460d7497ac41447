"""A tuning problem's spec (YAML): which gains, over which scenarios, judged how.

    mode: cascade                      # the law whose gains are tuned (controller.mode of every candidate); or a
                                       # list of laws, gains then a mapping law -> its gains: each tuned in turn
    gains:                             # NODE.NAME: the bounds of the search; log: searched in log space (low > 0)
      controller.cascade_kp: {low: 1.0, high: 40.0, log: true}
      controller.cascade_kv: {low: 0.2, high: 10.0, log: true}
    scenarios:                         # any study spec (sc_study.spec): the grid, Monte Carlo draws, a motion
      duration: 3.0
      axes:
        plant.load_mass: {from: 0.0, to: 5.0, count: 5}
    objective: {metric: final_error, aggregate: max}   # of |metric| over the scenarios: max, mean or pNN (p90)
    constraints:                       # over every scenario of a candidate
      tripped: false                   # no trip of the drive (diverged: false likewise)
      peak_iq_ref: {max: 8.0}          # a metric's bound: {max: X} and/or {min: X}
    search: {generations: 20, population: 16, seed: 1, sigma: 0.3}   # CMA-ES (sigma: in the unit box)
    maps:                              # optional: a study spec to map the shipped and the tuned gains over (judge
      axes: ...                        # over a few scenarios, map over many); default: the scenarios

:class:`SpecError` (sc_study.spec) is one line naming the key and the reason.
"""

from __future__ import annotations

import math
import pathlib
from typing import NamedTuple

from sc_study.spec import SpecError, Study, _checked, _split, load_study_spec, read_spec, study_tables

TOP_KEYS = ("mode", "gains", "scenarios", "objective", "constraints", "search", "maps")
FLAGS = ("tripped", "diverged")  # constraints that say "never"
SEARCH_DEFAULTS = {"generations": 20, "population": 16, "seed": 1, "sigma": 0.3}


class Gain(NamedTuple):
    """One tuned parameter: its key, bounds and whether it is searched in log space."""

    key: str
    low: float
    high: float
    log: bool

    def value(self, unit: float) -> float:
        """The gain at ``unit`` in [0, 1] of its range (log: geometric)."""
        unit = min(1.0, max(0.0, unit))
        if self.log:
            return self.low * (self.high / self.low) ** unit
        return self.low + (self.high - self.low) * unit

    def unit(self, value: float) -> float:
        """Where ``value`` lies in [0, 1] of the range (clipped)."""
        if self.log:
            position = math.log(value / self.low) / math.log(self.high / self.low) if value > 0 else 0.0
        else:
            position = (value - self.low) / (self.high - self.low)
        return min(1.0, max(0.0, position))


class Objective(NamedTuple):
    """The aggregate (max, mean or a percentile) of |metric| over a candidate's scenarios: smaller is better."""

    metric: str
    aggregate: str  # "max", "mean" or "pNN"

    @property
    def percentile(self) -> float | None:
        return float(self.aggregate[1:]) if self.aggregate.startswith("p") else None


class Bound(NamedTuple):
    """A constraint on one metric over every scenario: low <= value <= high (None: no bound that side)."""

    metric: str
    low: float | None
    high: float | None


class Tuning(NamedTuple):
    """A tuning spec, resolved."""

    mode: str
    gains: tuple[Gain, ...]
    study: Study  # the scenarios a candidate is judged over
    maps: Study  # the scenarios the shipped and the tuned gains are mapped over
    objective: Objective
    flags: tuple[str, ...]  # of FLAGS: must be false in every scenario
    bounds: tuple[Bound, ...]
    generations: int
    population: int
    seed: int
    sigma: float
    spec: dict


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(f"{where}: a finite number, got {value!r}")
    return float(value)


def _gain(key: str, raw, tables: dict, where: str) -> Gain:
    _split(key, tables, where)
    if not isinstance(raw, dict) or not {"low", "high"} <= set(raw) or not set(raw) <= {"low", "high", "log"}:
        raise SpecError(f"{where}: {{low, high[, log]}}, got {raw!r}")
    low, high = _number(raw["low"], f"{where}.low"), _number(raw["high"], f"{where}.high")
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise SpecError(f"{where}.log: true or false, got {log!r}")
    if not low < high:
        raise SpecError(f"{where}: the bounds [{low:g}, {high:g}] are empty")
    if log and low <= 0.0:
        raise SpecError(f"{where}: log needs low > 0, got {low:g}")
    for bound in (low, high):
        if not isinstance(_checked(key, bound, tables, where), float):
            raise SpecError(f"{where}: {key} is not a real-valued parameter")
    return Gain(key, low, high, log)


def _objective(raw, metrics: tuple[str, ...]) -> Objective:
    if not isinstance(raw, dict) or set(raw) != {"metric", "aggregate"}:
        raise SpecError(f"objective: {{metric, aggregate}}, got {raw!r}")
    metric, aggregate = raw["metric"], str(raw["aggregate"])
    if metric not in metrics:
        raise SpecError(f"objective.metric: no metric {metric!r} (one of {', '.join(metrics)})")
    if aggregate not in ("max", "mean"):
        try:
            percent = float(aggregate[1:]) if aggregate.startswith("p") else math.nan
        except ValueError:
            percent = math.nan
        if not 0.0 <= percent <= 100.0:
            raise SpecError(f"objective.aggregate: max, mean or pNN (a percentile, p90), got {aggregate!r}")
    return Objective(metric, aggregate)


def _constraints(raw, metrics: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[Bound, ...]]:
    if not isinstance(raw, dict):
        raise SpecError(f"constraints: a mapping of metric -> bound, got {raw!r}")
    flags, bounds = [], []
    for metric, bound in raw.items():
        where = f"constraints.{metric}"
        if metric in FLAGS:
            if bound is not False:
                raise SpecError(f"{where}: false (never), got {bound!r}")
            flags.append(metric)
            continue
        if metric not in metrics:
            raise SpecError(f"{where}: no metric {metric!r} (one of {', '.join((*FLAGS, *metrics))})")
        if not isinstance(bound, dict) or not bound or not set(bound) <= {"min", "max"}:
            raise SpecError(f"{where}: {{max: X}} and/or {{min: X}}, got {bound!r}")
        low = _number(bound["min"], f"{where}.min") if "min" in bound else None
        high = _number(bound["max"], f"{where}.max") if "max" in bound else None
        if low is not None and high is not None and low > high:
            raise SpecError(f"{where}: [{low:g}, {high:g}] is empty")
        bounds.append(Bound(metric, low, high))
    return tuple(flags), tuple(bounds)


def _search(raw) -> dict:
    if not isinstance(raw, dict):
        raise SpecError(f"search: a mapping ({', '.join(SEARCH_DEFAULTS)}), got {raw!r}")
    unknown = sorted(set(raw) - set(SEARCH_DEFAULTS))
    if unknown:
        raise SpecError(f"search.{unknown[0]}: unknown key (one of {', '.join(SEARCH_DEFAULTS)})")
    search = {**SEARCH_DEFAULTS, **raw}
    for key in ("generations", "population", "seed"):  # (cma takes a seed of 0 for "from the clock")
        value = search[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise SpecError(f"search.{key}: an integer >= 1, got {value!r}")
    if search["population"] < 2:
        raise SpecError(f"search.population: at least 2, got {search['population']}")
    sigma = _number(search["sigma"], "search.sigma")
    if not 0.0 < sigma <= 1.0:
        raise SpecError(f"search.sigma: in (0, 1] of the unit box, got {sigma:g}")
    return search


def load_tunings(path: str | pathlib.Path, metrics: tuple[str, ...]) -> list[Tuning]:
    """The tuning problems of the spec at ``path`` (``metrics``: the names an objective or a constraint may use): one,
    or, where ``mode`` is a list of laws and ``gains`` maps each law to its gains, one per law over the same
    scenarios, objective and constraints (the laws compared at their best). SpecError."""
    spec = read_spec(path, TOP_KEYS)
    unknown = sorted(set(spec) - set(TOP_KEYS))
    if unknown:
        raise SpecError(f"{unknown[0]}: unknown key (one of {', '.join(TOP_KEYS)})")
    for key in ("mode", "gains", "scenarios", "objective"):
        if key not in spec:
            raise SpecError(f"{key}: missing")
    tables = study_tables()
    if not isinstance(spec["mode"], list):
        return [_tuning(spec, _checked("controller.mode", spec["mode"], tables, "mode"), spec["gains"], "gains",
                        tables, metrics)]
    laws = [_checked("controller.mode", law, tables, "mode") for law in spec["mode"]]
    if not laws or len(set(laws)) != len(laws):
        raise SpecError(f"mode: a law or a list of different laws, got {spec['mode']!r}")
    if not isinstance(spec["gains"], dict) or sorted(spec["gains"]) != sorted(laws):
        raise SpecError(f"gains: with a list of laws, a mapping of each law ({', '.join(laws)}) to its gains, got "
                        f"{sorted(spec['gains']) if isinstance(spec['gains'], dict) else spec['gains']!r}")
    return [_tuning(spec, law, spec["gains"][law], f"gains.{law}", tables, metrics) for law in laws]


def _tuning(spec: dict, mode: str, raw_gains, where: str, tables: dict, metrics: tuple[str, ...]) -> Tuning:
    if not isinstance(raw_gains, dict) or not raw_gains:
        raise SpecError(f"{where}: a mapping of NODE.NAME -> {{low, high[, log]}}, got {raw_gains!r}")
    if "controller.mode" in raw_gains:
        raise SpecError(f"{where}.controller.mode: the mode is the spec's mode, not a gain")
    gains = tuple(_gain(key, raw, tables, f"{where}.{key}") for key, raw in raw_gains.items())
    tuned = {gain.key for gain in gains} | {"controller.mode"}
    studies = {}
    for key in ("scenarios", "maps"):
        raw = spec.get(key, spec["scenarios"])
        if not isinstance(raw, dict):
            raise SpecError(f"{key}: a study spec (duration, case, axes, random, fixed), got {raw!r}")
        studies[key] = load_study_spec(raw, key)
        clash = sorted(tuned & set(studies[key].keys) | tuned & set(raw.get("fixed", {}) or {}))
        if clash:
            raise SpecError(f"{key}: {clash[0]} is tuned (or the mode); the scenarios may not set it")
    objective = _objective(spec["objective"], metrics)
    flags, bounds = _constraints(spec.get("constraints", {}) or {}, metrics)
    search = _search(spec.get("search", {}) or {})
    return Tuning(mode, gains, studies["scenarios"], studies["maps"], objective, flags, bounds, search["generations"],
                  search["population"], search["seed"], float(search["sigma"]), spec)
