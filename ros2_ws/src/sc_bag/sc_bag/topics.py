"""The topics of a run and their message types (what the recorder subscribes to).

Names here are as a bag of an axis at the root namespace holds them ("/drive/state"): the names the
readers use. The recorder subscribes to the loop's topics by their relative names (sc_runtime.topics),
so that a namespaced recorder records its own axis; sc_bag.bag_reader maps a namespaced bag's names
("/axis1/drive/state") back to these.
"""

from __future__ import annotations

import importlib

from sc_runtime.topics import (
    TOPIC_CLOCK,
    TOPIC_CONTROLLER_STATE,
    TOPIC_CURRENT_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_DRIVE_STATE,
    TOPIC_JOINTS,
    TOPIC_MOVE_SLIDER,
    TOPIC_PWM,
    TOPIC_RUN_REPORT,
)

# Topics whose messages carry the simulated time of their sample in their first field.
SIM_STAMPED = {f"/{topic}": type_name for topic, type_name in {
    TOPIC_CLOCK: "rosgraph_msgs/msg/Clock",
    TOPIC_DRIVE_STATE: "sc_interfaces/msg/DriveState",
    TOPIC_PWM: "sc_interfaces/msg/PwmCommand",
    TOPIC_JOINTS: "sensor_msgs/msg/JointState",
    TOPIC_CURRENT_COMMAND: "sc_interfaces/msg/CurrentCommand",
    TOPIC_CONTROLLER_STATE: "sc_interfaces/msg/ControllerState",
}.items()}
# Topics stamped by a node's own clock (or not at all): logged at the latest simulated time seen.
OTHER = {
    f"/{TOPIC_RUN_REPORT}": "sc_interfaces/msg/RunReport",  # RUN_REPORT
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    "/rosout": "rcl_interfaces/msg/Log",
    TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}
# The MoveSlider action's topics (position_controller_node's ~/move_slider): its feedback (a stamp inside) and the
# goals' status changes, logged at the latest simulated time seen.
MOVE_SLIDER = f"/{TOPIC_MOVE_SLIDER}"
ACTION_FEEDBACK = f"{MOVE_SLIDER}/_action/feedback"
ACTION_STATUS = f"{MOVE_SLIDER}/_action/status"
ACTION = {ACTION_FEEDBACK: "sc_interfaces/action/MoveSlider_FeedbackMessage",
          ACTION_STATUS: "action_msgs/msg/GoalStatusArray"}
RUN_TOPICS = {**SIM_STAMPED, **OTHER, **ACTION}
# The topics that move with the axis's namespace (the rest are the ROS graph's own).
RUN_REPORT = f"/{TOPIC_RUN_REPORT}"
NAMESPACED = frozenset({*SIM_STAMPED, RUN_REPORT, *ACTION})


def subscribed_name(topic: str) -> str:
    """The name the recorder subscribes to: relative for an axis's topic, else absolute."""
    return topic[1:] if topic in NAMESPACED else topic


def in_namespace(topic: str, namespace: str) -> str:
    """A root name of RUN_TOPICS as the bag of the axis in ``namespace`` holds it."""
    return f"{namespace.rstrip('/')}{topic}" if topic in NAMESPACED else topic


def message_class(type_name: str):
    """'pkg/msg/Name' (or an action's 'pkg/action/Name_FeedbackMessage') -> the rosidl-generated Python class."""
    package, kind, name = type_name.split("/")
    module = importlib.import_module(f"{package}.{kind}")
    if kind == "action":  # the action's messages are attributes of its class's Impl
        action, _, part = name.partition("_")
        return getattr(getattr(module, action).Impl, part)
    return getattr(module, name)
