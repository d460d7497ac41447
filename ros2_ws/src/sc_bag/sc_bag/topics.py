"""The topics of a run and their message types (what the recorder subscribes to)."""

from __future__ import annotations

import importlib

from sc_runtime.topics import (
    TOPIC_CLOCK,
    TOPIC_CONTROLLER_STATE,
    TOPIC_CURRENT_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_DRIVE_STATE,
    TOPIC_JOINTS,
    TOPIC_PWM,
    TOPIC_RUN_REPORT,
)

# Topics whose messages carry the simulated time of their sample in their first field.
SIM_STAMPED = {
    TOPIC_CLOCK: "rosgraph_msgs/msg/Clock",
    TOPIC_DRIVE_STATE: "sc_interfaces/msg/DriveState",
    TOPIC_PWM: "sc_interfaces/msg/PwmCommand",
    TOPIC_JOINTS: "sensor_msgs/msg/JointState",
    TOPIC_CURRENT_COMMAND: "sc_interfaces/msg/CurrentCommand",
    TOPIC_CONTROLLER_STATE: "sc_interfaces/msg/ControllerState",
}
# Topics stamped by a node's own clock (or not at all): logged at the latest simulated time seen.
OTHER = {
    TOPIC_RUN_REPORT: "sc_interfaces/msg/RunReport",
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    "/rosout": "rcl_interfaces/msg/Log",
    TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}
RUN_TOPICS = {**SIM_STAMPED, **OTHER}


def message_class(type_name: str):
    """'pkg/msg/Name' -> the rosidl-generated Python class."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)
