"""Scripted events of a run (``run_system --events FILE.yaml``, ``reference_loop --events``): parameter changes on any
node, and outages of the controller's link, at simulated times. Pure (no ROS).

The file is a list; each event has a ``time`` [s of simulated time] and either ``set`` (NODE.NAME: VALUE of run-time
parameters, NODE one of plant, foc, controller) or ``outage`` (a duration [s]: the link lost in both directions from
``time`` for that long, sc_model.link). For example (sc_system/config/events_example.yaml)::

    - time: 1.5
      set: {plant.load_mass: 1.4}
    - time: 2.5
      outage: 0.03

A change applies from the first period (the plant, the FOC) or position sample (the controller) whose stamp is at
or after its time, as the node's own parameter change (checked as one, published on /parameter_events, so in the
bag); an outage becomes the link's ``link.outage_starts`` / ``link.outage_ends`` before the run starts. In lock-step
a run with events is deterministic, and the reference loop takes the same file (:func:`setups_at`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import NamedTuple

NODES = ("plant", "foc", "controller")


class Event(NamedTuple):
    """One scripted event: at ``time`` [s], ``changes`` (node -> name -> value), or an outage of ``outage`` [s]."""

    time: float
    changes: dict
    outage: float = 0.0


def parse_events(document: object, tables: dict, where: str = "events") -> list[Event]:
    """The events of a parsed events file (``tables``: sc_system.parameters.node_parameter_tables()); ValueError
    with one line naming the event and the key when one is not usable. Sorted by time (a stable sort: events of one
    time keep their order)."""
    from sc_runtime.parameters import as_value, check_value

    if not isinstance(document, list):
        raise ValueError(f"{where}: a list of events (time, and set or outage) expected")
    events = []
    for i, entry in enumerate(document, 1):
        at = f"{where}: event {i}"
        if not isinstance(entry, dict) or "time" not in entry or len(set(entry) & {"set", "outage"}) != 1 \
                or set(entry) - {"time", "set", "outage"}:
            raise ValueError(f"{at}: a mapping of time and either set or outage expected, got {entry!r}")
        time = entry["time"]
        if isinstance(time, bool) or not isinstance(time, int | float) or not math.isfinite(time) or time < 0:
            raise ValueError(f"{at}: time must be a finite number of seconds >= 0, got {time!r}")
        if "outage" in entry:
            length = entry["outage"]
            if isinstance(length, bool) or not isinstance(length, int | float) or not (math.isfinite(length)
                                                                                      and length > 0):
                raise ValueError(f"{at}: outage must be a finite duration > 0 s, got {length!r}")
            events.append(Event(float(time), {}, float(length)))
            continue
        if not isinstance(entry["set"], dict) or not entry["set"]:
            raise ValueError(f"{at}: set must be a mapping of NODE.NAME: VALUE")
        changes: dict[str, dict] = {}
        for key, value in entry["set"].items():
            node, _, name = str(key).partition(".")
            if node == "link" or name.startswith("link."):
                raise ValueError(f"{at}: {key}: the link changes at a time by an outage event, not by set")
            if node not in NODES or node not in tables:
                raise ValueError(f"{at}: {key!r} is not NODE.NAME with NODE one of {', '.join(NODES)}")
            spec = tables[node][0].get(name)
            if spec is None:
                raise ValueError(f"{at}: {key}: {node} has no parameter {name!r}")
            if spec.read_only:
                raise ValueError(f"{at}: {key} cannot change while running")
            value = as_value(spec.type, value)
            reason = check_value(spec, value)
            if reason:
                raise ValueError(f"{at}: {key} {reason}")
            changes.setdefault(node, {})[name] = value
        events.append(Event(float(time), changes))
    return sorted(events, key=lambda event: event.time)


def load_events(path: str, tables: dict) -> list[Event]:
    """The events of the file at ``path`` (:func:`parse_events`); ValueError with one line."""
    from sc_runtime.cli import read_yaml

    return parse_events(read_yaml(path), tables, str(path))


def check_settings(events: Sequence[Event], settings: dict[str, dict], tables: dict) -> None:
    """Raise ValueError naming the event when a node's whole setting after it (``settings``: node -> the values it
    starts with) is not usable (the node's own check)."""
    values = {node: {**{name: spec.default for name, spec in tables[node][0].items()}, **settings.get(node, {})}
              for node in NODES}
    for event in events:
        for node, changes in event.changes.items():
            values[node].update(changes)
            try:
                tables[node][1](values[node])
            except ValueError as error:
                raise ValueError(f"events: the change at {event.time:g} s ({node}: {changes}): {error}") from None


def outages(events: Sequence[Event]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The events' outages as the link's (outage_starts, outage_ends) [s]."""
    spans = [(e.time, e.time + e.outage) for e in events if e.outage > 0.0]
    return tuple(s for s, _ in spans), tuple(e for _, e in spans)


def join_outages(link: dict, events: Sequence[Event]) -> None:
    """Add the events' outages to the link's settings ``link`` (name -> value: outage_starts, outage_ends [s]), in time
    order; ValueError when the two given arrays differ in length."""
    starts, ends = outages(events)
    if not starts:
        return
    given = tuple(link.get("outage_starts", ())), tuple(link.get("outage_ends", ()))
    if len(given[0]) != len(given[1]):
        raise ValueError(f"link.outage_starts and link.outage_ends must have the same length, got {len(given[0])} "
                         f"and {len(given[1])}")
    pairs = sorted(zip((*given[0], *starts), (*given[1], *ends), strict=True))
    link["outage_starts"], link["outage_ends"] = tuple(p[0] for p in pairs), tuple(p[1] for p in pairs)


def node_schedules(events: Sequence[Event]) -> dict[str, str]:
    """Each node's ``scheduled_parameters``: a JSON list of [time [s], {name: value}] (nodes without a change: none)."""
    schedules: dict[str, list] = {}
    for event in events:
        for node, changes in event.changes.items():
            schedules.setdefault(node, []).append([event.time, {k: list(v) if isinstance(v, tuple) else v
                                                                for k, v in changes.items()}])
    return {node: json.dumps(schedule) for node, schedule in schedules.items()}


def setups_at(events: Sequence[Event], mode: str = "adaptive", case: str = "nominal",
              overrides: dict[str, dict] | None = None):
    """The reference loop's setups of a run with ``events``: (the setup at 0, [(time [s], the setup from then on)])
    (``overrides``: node -> name -> value at the start, plant/controller/foc/link; the outages join the link's)."""
    from sc_system.reference_loop import make_setup

    given = {node: dict((overrides or {}).get(node, {})) for node in (*NODES, "link")}
    join_outages(given["link"], events)

    def setup():
        controller = dict(given["controller"])
        return make_setup(controller.pop("mode", mode), case, given["plant"], controller, given["foc"], given["link"])

    first, later = setup(), []
    for event in events:
        if event.changes:
            for node, changes in event.changes.items():
                given[node].update(changes)
            later.append((event.time, setup()))
    return first, later
