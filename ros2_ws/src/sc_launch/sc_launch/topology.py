"""Who subscribes to what in a run, and from it the subscriber counts each publisher waits for.

A lock-step publisher does not start (the plant takes no step, a node sends no report) before its
``expected_*_subscribers`` readers are matched, so that no message of the run is lost. Those counts
are not written anywhere: each is the number of subscriptions to the topic among the run's
participants (:data:`SUBSCRIPTIONS`: the three nodes, the recorder when recording, the launcher's
own node, its goal client when there are scripted goals), plus what the caller says it adds itself
(``extra_listeners``, e.g. a test's probe on ``/joint_states``). Topic names are the loop's relative
ones (``sc_runtime.topics``): they resolve in the run's namespace.
"""

from __future__ import annotations

from collections.abc import Mapping

from sc_runtime.topics import (
    TOPIC_CLOCK,
    TOPIC_CONTROLLER_STATE,
    TOPIC_CURRENT_COMMAND,
    TOPIC_DRIVE_STATE,
    TOPIC_JOINTS,
    TOPIC_MOVE_SLIDER,
    TOPIC_PWM,
    TOPIC_RUN_REPORT,
)

from sc_launch.errors import BadArgumentError

ACTION_TOPICS = {part: f"{TOPIC_MOVE_SLIDER}/_action/{part}" for part in ("feedback", "status")}
SUBSCRIPTIONS: dict[str, tuple[str, ...]] = {  # participant -> the topics it subscribes to
    "plant": (TOPIC_PWM,),
    "foc": (TOPIC_DRIVE_STATE, TOPIC_CURRENT_COMMAND, TOPIC_CLOCK),  # /clock: use_sim_time
    "controller": (TOPIC_JOINTS, TOPIC_CLOCK),
    "recorder": (TOPIC_DRIVE_STATE, TOPIC_PWM, TOPIC_JOINTS, TOPIC_CURRENT_COMMAND, TOPIC_CONTROLLER_STATE,
                 TOPIC_CLOCK, TOPIC_RUN_REPORT, *ACTION_TOPICS.values()),  # every topic of the run
    "launcher": (TOPIC_RUN_REPORT,),  # run_system's node: every node's report
    "goal_client": tuple(ACTION_TOPICS.values()),  # run_system's MoveSlider client (--goals)
}
WAITS: dict[str, dict[str, str]] = {  # node -> the parameter of a subscriber count -> its topic
    "plant": {"expected_state_subscribers": TOPIC_DRIVE_STATE, "expected_joint_subscribers": TOPIC_JOINTS,
              "expected_clock_subscribers": TOPIC_CLOCK, "expected_report_subscribers": TOPIC_RUN_REPORT},
    "foc": {"expected_pwm_subscribers": TOPIC_PWM, "expected_report_subscribers": TOPIC_RUN_REPORT},
    "controller": {"expected_command_subscribers": TOPIC_CURRENT_COMMAND,
                   "expected_state_subscribers": TOPIC_CONTROLLER_STATE,
                   "expected_report_subscribers": TOPIC_RUN_REPORT},
    "recorder": {"expected_report_subscribers": TOPIC_RUN_REPORT},  # (its own subscription counts too)
}
TOPICS = tuple(dict.fromkeys(topic for topics in SUBSCRIPTIONS.values() for topic in topics))


def participants(recording: bool, goals: bool) -> frozenset[str]:
    """Who takes part in a run: the three nodes and the launcher, the recorder when ``recording``, the goal
    client when there are scripted ``goals``."""
    return frozenset({"plant", "foc", "controller", "launcher"} | ({"recorder"} if recording else set())
                     | ({"goal_client"} if goals else set()))


def listeners(extra: Mapping[str, int], namespace: str = "/") -> dict[str, int]:
    """``extra`` with each topic as its relative name (``/joint_states``, ``joint_states`` and, in namespace
    ``/axis1``, ``/axis1/joint_states`` are one topic); BadArgumentError for a topic that is not the run's or a
    count that is not an integer >= 1."""
    prefix = namespace.rstrip("/") + "/"
    counts: dict[str, int] = {}
    for topic, count in extra.items():
        name = str(topic)
        name = name[len(prefix):] if name.startswith(prefix) else name.lstrip("/")
        if name not in TOPICS:
            raise BadArgumentError(f"--listen {topic!r}: not a topic whose publisher waits for its subscribers "
                                   f"(one of {', '.join('/' + t for t in TOPICS)})")
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise BadArgumentError(f"--listen {topic!r}: the count of listeners must be an integer >= 1, got "
                                   f"{count!r}")
        counts[name] = counts.get(name, 0) + count
    return counts


def subscribers(topic: str, present: frozenset[str], extra: Mapping[str, int]) -> int:
    """How many subscriptions ``topic`` (relative) has in a run of ``present`` participants, plus ``extra``'s
    (as :func:`listeners` returns them)."""
    return sum(topic in SUBSCRIPTIONS[who] for who in present) + extra.get(topic, 0)


def subscriber_counts(present: frozenset[str], extra: Mapping[str, int]) -> dict[str, dict[str, int]]:
    """Node -> its ``expected_*_subscribers`` parameters -> value, for every node of ``present``."""
    return {node: {name: subscribers(topic, present, extra) for name, topic in waits.items()}
            for node, waits in WAITS.items() if node in present}


def goal_listeners(present: frozenset[str], extra: Mapping[str, int]) -> dict[str, int]:
    """The subscribers of the MoveSlider action's topics the goal client waits for before it sends a goal:
    ``feedback`` and ``status`` -> count (itself, the recorder, ``extra``'s)."""
    return {part: subscribers(topic, present, extra) for part, topic in ACTION_TOPICS.items()}
