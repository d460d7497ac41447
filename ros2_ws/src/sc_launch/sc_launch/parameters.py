"""The parameter compiler: a run's case, controller and ``--param`` overrides -> each node's ROS parameters,
checked as the nodes check them, with the subscriber counts of the run's topology (sc_launch.topology) and the
values one node takes from another's (sc_system.parameters.couple); and the run's parameter file."""

from __future__ import annotations

import contextlib
import json
import math
import pathlib
from typing import TYPE_CHECKING

import yaml

from sc_launch.deployment import NODE_NAMES
from sc_launch.errors import BadArgumentError
from sc_launch.topology import listeners, participants, subscriber_counts

if TYPE_CHECKING:
    from sc_launch.options import RunOptions

START_TIMEOUT = 30.0  # [s] the plant waits for every peer of a launched run before it fails the run


def parse_param(text: str, tables: dict) -> tuple[str, str, object]:
    """'NODE.NAME=VALUE' -> (node, name, value of the parameter's type), or BadArgumentError with the reason."""
    from sc_runtime.parameters import as_value, check_value

    try:
        target, raw = text.split("=", 1)
        node, name = target.split(".", 1)
    except ValueError:
        raise BadArgumentError(f"--param {text!r} is not NODE.NAME=VALUE") from None
    if node not in tables:
        raise BadArgumentError(f"--param {text!r}: NODE must be one of {', '.join(tables)}")
    specs = tables[node][0]
    if name not in specs:
        raise BadArgumentError(f"--param {text!r}: {NODE_NAMES.get(node, node)} has no parameter {name!r}")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    if specs[name].type is float and isinstance(value, str):
        with contextlib.suppress(ValueError):
            value = float(value)  # nan, inf
    if specs[name].type is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if specs[name].type is str and value is not None and not isinstance(value, str):
        value = raw
    if specs[name].type is tuple and isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (float(value),)  # one element: link.outage_starts=2.5
    value = as_value(specs[name].type, value)
    reason = check_value(specs[name], value)
    if reason:
        raise BadArgumentError(f"--param {text!r}: {name} {reason}")
    return node, name, value


def file_parameters(path: str, tables: dict) -> list[tuple[str, str, object]]:
    """The (node, name, value) of a ROS 2 parameter file (``/**/position_controller_node: ros__parameters: ...``, a
    section per node by its name, in any namespace, or ``/**`` for every node that has the parameter; nested names
    flattened as ROS does, ``nominal.crank_mass``), each checked as ``--param`` is; BadArgumentError naming the file
    and the key. The link's ``link.NAME`` go to the group ``link`` (both its ends)."""
    from sc_runtime.cli import read_yaml
    from sc_runtime.parameters import as_value, check_value
    from sc_system.parameters import LINK_PREFIX

    try:
        document = read_yaml(path)
    except ValueError as error:
        raise BadArgumentError(f"--params-file {error}") from None
    nodes = {name: short for short, name in NODE_NAMES.items() if short in tables}
    if not isinstance(document, dict):
        raise BadArgumentError(f"--params-file {path}: a mapping of node -> ros__parameters expected")
    found = []
    for section, body in document.items():
        node = nodes.get(str(section).rstrip("/").rsplit("/", 1)[-1])
        every = str(section) == "/**"
        if (node is None and not every) or not isinstance(body, dict) or set(body) != {"ros__parameters"}:
            raise BadArgumentError(f"--params-file {path}: {section!r} is not a section of "
                                   f"{', '.join(nodes)} (or /**) with ros__parameters")
        for name, value in _flat(body["ros__parameters"]):
            if name.startswith(LINK_PREFIX) and "link" in tables:
                node, name = "link", name[len(LINK_PREFIX):]
            elif every:
                node = next((n for n in nodes.values() if name in tables[n][0]), None)
                if node is None:
                    raise BadArgumentError(f"--params-file {path}: {section}: no node has a parameter {name!r}")
            spec = tables[node][0].get(name)
            if spec is None:
                raise BadArgumentError(f"--params-file {path}: {section}: {NODE_NAMES.get(node, node)} has no "
                                       f"parameter {name!r}")
            value = as_value(spec.type, value)
            reason = check_value(spec, value)
            if reason:
                raise BadArgumentError(f"--params-file {path}: {section}: {name} {reason}")
            found.append((node, name, value))
    return found


def _flat(values: dict, prefix: str = "") -> list[tuple[str, object]]:
    out = []
    for name, value in (values or {}).items():
        if isinstance(value, dict):
            out += _flat(value, f"{prefix}{name}.")
        else:
            out.append((f"{prefix}{name}", value))
    return out


def node_parameters(options: RunOptions, tables: dict) -> dict[str, dict[str, object]]:
    """The ROS parameters each node is started with (the recorder's too, when recording), checked; ``tables``:
    sc_launch.names.node_parameter_tables()."""
    from sc_plant.config import load_cases
    from sc_system.parameters import couple, link_to_ends

    lockstep = options.lockstep
    # The drive brings itself up (autostart) unless scripted goals must reach the controller before its power
    # stage is enabled: then the launcher drives the lifecycle (sc_launch.lifecycle), and waits for its services.
    autostart = not options.goals
    counts = subscriber_counts(participants(options.recording, bool(options.goals)),
                               listeners(options.extra_listeners, options.namespace))
    params: dict[str, dict[str, object]] = {
        "plant": {**load_cases()[options.case], "duration": float(options.duration), "lockstep": lockstep,
                  "start_timeout": START_TIMEOUT, "autostart": autostart,
                  **counts["plant"]},
        "foc": {"lockstep": lockstep, "use_sim_time": True, "autostart": autostart, **counts["foc"]},
        "controller": {"mode": options.controller, "lockstep": lockstep, "use_sim_time": True,
                       **counts["controller"]},
        "link": {},  # both ends' link.* (sc_system.parameters.link_to_ends)
    }
    if options.recording:
        params["recorder"] = {"output": str(pathlib.Path(options.out).resolve()), "compression": options.compression,
                              "lockstep": lockstep,
                              **counts["recorder"]}
    overrides: dict[str, dict[str, object]] = {}
    given = file_parameters(options.params_file, tables) if options.params_file else []
    given += [parse_param(text, tables) for text in options.param]  # the command line last: it wins
    for node, name, value in given:
        params[node][name] = value
        overrides.setdefault(NODE_NAMES.get(node, node), {})[name] = value
    events = scheduled_events(options, params, tables)
    try:
        link_to_ends(params)
    except ValueError as error:
        raise BadArgumentError(str(error)) from None
    if options.recording:  # what the run is, into the bag's metadata (custom_data), for sc_bag analyze
        params["recorder"]["run_metadata"] = json.dumps({
            "case": options.case, "controller": params["controller"]["mode"], "deployment": options.deployment,
            "mode": options.mode, "duration": float(options.duration), "parameters": overrides,
            "events": [event._asdict() for event in events]})
    couple(params, lambda node, name: tables[node][0][name].default)
    if options.goals and not any(text.startswith("controller.target_position=") for text in options.param):
        params["controller"]["target_position"] = initial_slider_position(params["plant"], tables["plant"][0])
    for node, (specs, check) in tables.items():  # the whole setting of each node, as the node will check it
        if node not in params:
            continue  # (a group, checked with the nodes that hold it)
        values = {name: spec.default for name, spec in specs.items()}
        values.update(params[node])
        try:
            check(values)
        except ValueError as error:
            given = [text for text in options.param if text.startswith(f"{node}.")]
            raise BadArgumentError(f"{NODE_NAMES[node]}: {error}" + (f" (with {' '.join(given)})" if given else "")) \
                from None
    return params


def scheduled_events(options: RunOptions, params: dict[str, dict[str, object]], tables: dict) -> list:
    """--events: the events file's changes into each node's scheduled_parameters and its outages into the link's
    (sc_system.events), checked with each node's whole setting after every change; BadArgumentError with one line."""
    if not options.events:
        return []
    from sc_system.events import check_settings, join_outages, load_events, node_schedules

    try:
        events = load_events(options.events, tables)
        check_settings(events, params, tables)
    except ValueError as error:
        raise BadArgumentError(f"--events {error}") from None
    for node, schedule in node_schedules(events).items():
        params[node]["scheduled_parameters"] = schedule
    try:
        join_outages(params["link"], events)
    except ValueError as error:
        raise BadArgumentError(str(error)) from None
    return events


def initial_slider_position(plant: dict[str, object], specs: dict) -> float:
    """--goals: the slider's position at the plant's initial crank angle [m] (it holds there until a goal)."""
    from sc_model.mechanism import slider_position
    from sc_model.params import params_from_mapping

    values = {**{name: spec.default for name, spec in specs.items()}, **plant}
    try:
        return slider_position(float(values["initial_crank_angle"]), params_from_mapping(values))
    except (ValueError, TypeError, KeyError):
        return math.nan  # a bad plant setting: the plant's own check (before the controller's) says what is wrong


def write_params_file(params: dict[str, dict[str, object]], path: pathlib.Path,
                      namespace: str = "/") -> pathlib.Path:
    """The run's parameters as one ROS 2 parameter file, a section per node by its fully qualified name
    (what every process loads)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    prefix = namespace.rstrip("/")
    path.write_text(yaml.safe_dump({f"{prefix}/{NODE_NAMES[short]}": {"ros__parameters": {
        name: list(value) if isinstance(value, tuple) else value for name, value in values.items()}}
        for short, values in params.items()}, sort_keys=False))
    return path
