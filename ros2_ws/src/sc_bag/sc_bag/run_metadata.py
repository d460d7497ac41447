"""What a run is, in its bag's metadata: the recorder's ``run_metadata`` parameter, written into rosbag2's
``custom_data`` of metadata.yaml (a map of string to string), read back by ``sc_bag analyze``.

run_system.py fills it (keys ``case``, ``controller``, ``deployment``, ``mode``, ``duration``, and
``parameters``: the nodes' --param overrides as one JSON text, {node name: {parameter: value}}); a recorder
started by hand records none unless given one (``-p run_metadata:='{case: load, controller: robust}'``).
No ROS import.
"""

from __future__ import annotations

import json

import yaml

from sc_bag.bag_writer import check_custom_data

PARAMETERS = "parameters"  # the key whose value is the nodes' parameter overrides (JSON)


def parse_run_metadata(text: str) -> dict[str, str]:
    """The entries of a ``run_metadata`` value: a JSON or YAML mapping of names to strings, numbers, booleans,
    lists or mappings (stored as their JSON text); "" (or blank) for none. ValueError with one line otherwise."""
    if not text.strip():
        return {}
    try:
        value = json.loads(text)
    except ValueError:
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as error:
            mark = getattr(error, "problem_mark", None)
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
            raise ValueError(f"run_metadata is neither JSON nor YAML ({getattr(error, 'problem', None) or 'unreadable'}"
                             f"{where}): {text!r}") from None
    if not isinstance(value, dict):
        raise ValueError(f"run_metadata must be a mapping of names to values (JSON or YAML), got {text!r}")
    entries = {}
    for key, item in value.items():
        if not isinstance(key, str) or not key:
            raise ValueError(f"run_metadata: the key {key!r} is not a name (a non-empty string)")
        if item is None:
            raise ValueError(f"run_metadata: {key} has no value")
        try:
            entries[key] = item if isinstance(item, str) else json.dumps(item)
        except (TypeError, ValueError):
            raise ValueError(f"run_metadata: {key}'s value {item!r} is not a string, number, boolean, list or "
                             "mapping") from None
    try:
        check_custom_data(entries)
    except ValueError as error:
        raise ValueError(f"run_metadata: {error}") from None
    return entries


def run_parameters(entries: dict[str, str]) -> dict[str, dict[str, object]]:
    """The nodes' parameter overrides of a run's metadata ({node name: {parameter: value}}); {} when there are
    none or they are unreadable."""
    try:
        value = json.loads(entries.get(PARAMETERS, "{}"))
    except ValueError:
        return {}
    if not isinstance(value, dict):
        return {}
    return {node: dict(values) for node, values in value.items() if isinstance(values, dict)}


def run_outages(entries: dict[str, str]) -> list[tuple[float, float]]:
    """The controller's link's outages of a run [(start, end) in s of simulated time]: its ``--param
    link.outage_*`` and its ``--events`` outages (``events``: the events as JSON); [] when none or unreadable."""
    link = run_parameters(entries).get("link", {})
    spans = list(zip(link.get("outage_starts", ()) or (), link.get("outage_ends", ()) or (), strict=False))
    try:
        events = json.loads(entries.get("events", "[]"))
        spans += [(float(e["time"]), float(e["time"]) + float(e["outage"])) for e in events
                  if isinstance(e, dict) and float(e.get("outage", 0.0)) > 0.0]
    except (ValueError, TypeError, KeyError):
        pass
    return sorted((float(s), float(e)) for s, e in spans)
