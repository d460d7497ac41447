"""The controller's link's parameters (sc_model.link: what they mean), without the compiler: the launcher and the
parameter tables read them (a run's start loads no numba)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

PREFIX = "link."  # the link's parameters on the nodes of its two ends: link.latency, ...


class LinkParams(NamedTuple):
    """The link's parameters in a run's units (the nodes' ``link.*`` parameters)."""

    latency: float = 0.0  # [s]
    jitter: float = 0.0  # [s]
    sample_loss: float = 0.0  # probability
    command_loss: float = 0.0  # probability
    outage_starts: tuple[float, ...] = ()  # [s] of simulated time
    outage_ends: tuple[float, ...] = ()  # [s]
    seed: int = 1


LINK_FIELDS = LinkParams._fields


def link_from_mapping(values: Mapping[str, object]) -> LinkParams:
    """The link among a node's parameter ``values`` (``link.latency``, ...; the defaults for those absent)."""
    defaults = LinkParams()
    fields = {}
    for name, default in zip(LINK_FIELDS, defaults, strict=True):
        value = values.get(PREFIX + name, default)
        fields[name] = tuple(float(v) for v in value) if isinstance(default, tuple) else type(default)(value)
    return LinkParams(**fields)


def check_link(link: LinkParams) -> None:
    """Raise ValueError naming the parameter when ``link`` is not a link (negative or non-finite times, a
    probability outside [0, 1], outages of two lengths or one that ends before it starts)."""
    for name in ("latency", "jitter"):
        value = getattr(link, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{PREFIX}{name} must be a finite number of seconds >= 0, got {value}")
    for name in ("sample_loss", "command_loss"):
        value = getattr(link, name)
        if not 0.0 <= value <= 1.0:  # (NaN is in no range)
            raise ValueError(f"{PREFIX}{name} must be a probability in [0, 1], got {value}")
    starts, ends = link.outage_starts, link.outage_ends
    if len(starts) != len(ends):
        raise ValueError(f"{PREFIX}outage_starts and {PREFIX}outage_ends must have the same length, got "
                         f"{len(starts)} and {len(ends)}")
    for i, (start, end) in enumerate(zip(starts, ends, strict=True)):
        if not (math.isfinite(start) and math.isfinite(end) and start >= 0.0):
            raise ValueError(f"{PREFIX}outage_starts/{PREFIX}outage_ends: outage {i + 1} must be finite times >= 0 s, "
                             f"got [{start}, {end})")
        if end <= start:
            raise ValueError(f"{PREFIX}outage_ends: outage {i + 1} ends at {end} s, not after it starts ({start} s)")
    if link.seed < 0:
        raise ValueError(f"{PREFIX}seed must be >= 0, got {link.seed}")


def is_ideal(link: LinkParams) -> bool:
    """True for the ideal link (the defaults): nothing delayed, nothing lost."""
    return (link.latency == 0.0 and link.jitter == 0.0 and link.sample_loss == 0.0 and link.command_loss == 0.0
            and not link.outage_starts)


def link_specs_table() -> dict[str, tuple[str, float | None, float | None]]:
    """name -> (description, low, high) of the ``link.*`` parameters (checked further by :func:`check_link`)."""
    return {
        "latency": ("the link's latency: a command applies from t_k + latency + jitter_k [s]", 0.0, 10.0),
        "jitter": ("the link's jitter: jitter_k uniform in [0, jitter), seeded [s]", 0.0, 10.0),
        "sample_loss": ("the probability that the link loses a joint sample (seeded)", 0.0, 1.0),
        "command_loss": ("the probability that the link loses a current command (seeded)", 0.0, 1.0),
        "outage_starts": ("starts of the link's outages, both directions lost [s of simulated time]", 0.0, None),
        "outage_ends": ("their ends (one per start, after it) [s]", 0.0, None),
        "seed": ("the seed of the link's draws", 0, None),
    }
