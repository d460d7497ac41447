"""--goals: the scripted MoveSlider goals of a run, checked before anything starts, sent to the controller
before the run begins (each starts at its simulated time, so the run is deterministic), and their results."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

from sc_launch.errors import BadArgumentError
from sc_launch.parameters import START_TIMEOUT
from sc_launch.spin import spin_for

if TYPE_CHECKING:
    from sc_launch.options import RunOptions

GOAL_DISCOVERY_SETTLE = 0.5  # [s] between finding the action server and sending it the goals
GOAL_STATUS = {4: "succeeded", 5: "canceled", 6: "aborted"}


class GoalError(Exception):
    """The scripted goals could not be sent (the controller's action server did not come)."""


def scripted_goals(options: RunOptions, params: dict, tables: dict) -> list:
    """--goals FILE: its goals (sc_controller.goals.load_goals), checked against the controller's nominal model
    of this run's parameters ``params``; BadArgumentError with the reason."""
    if not options.goals:
        return []
    from sc_controller.config import nominal_params
    from sc_controller.goals import load_goals

    values = {**{name: spec.default for name, spec in tables["controller"][0].items()}, **params["controller"]}
    try:
        return load_goals(options.goals, nominal_params(values))
    except ValueError as error:
        raise BadArgumentError(f"--goals {error}") from None


def send_goals(node, executor, namespace: str, goals: list, listeners: Mapping[str, int],
               alive: Callable[[], bool], timeout: float = START_TIMEOUT) -> list[dict]:
    """Send every goal to the controller's ~/move_slider once the action's ``feedback`` and ``status`` topics
    have their ``listeners`` (sc_launch.topology.goal_listeners: this client, the recorder, ...). Returns per
    goal a record whose "future" completes with its result; GoalError when the server (or a listener) does
    not come within ``timeout`` [s] or a goal is not accepted."""
    from rclpy.action import ActionClient
    from sc_interfaces.action import MoveSlider
    from sc_runtime.topics import TOPIC_MOVE_SLIDER

    name = f"{namespace.rstrip('/')}/{TOPIC_MOVE_SLIDER}"
    client = ActionClient(node, MoveSlider, name)

    def ready() -> bool:
        return client.server_is_ready() and all(node.count_subscribers(f"{name}/_action/{topic}") >= count
                                                for topic, count in listeners.items())

    spin_for(executor, lambda: ready() or not alive(), timeout)
    if not ready():
        raise GoalError(f"the action server {name} (or the recorder's subscription to it) did not come within "
                        f"{timeout:g} s")
    # The server's side of the discovery may lag this side's on a loaded machine: Fast DDS drops a response to a
    # client whose reader the server has not matched yet ("failed to send response (timeout)").
    spin_for(executor, lambda: False, GOAL_DISCOVERY_SETTLE)
    sent = [client.send_goal_async(MoveSlider.Goal(**goal._asdict())) for goal in goals]
    spin_for(executor, lambda: all(f.done() for f in sent) or not alive(), timeout)
    records = []
    for goal, future in zip(goals, sent, strict=True):
        if not future.done() or not future.result().accepted:
            raise GoalError(f"the goal {goal} was not accepted")
        records.append({"goal": goal._asdict(), "future": future.result().get_result_async()})
    return records


def goal_outcomes(records: list[dict]) -> list[dict]:
    """The goals with their results (status, message, errors [m], peak current [A]) for run.json."""
    outcomes = []
    for record in records:
        future, entry = record["future"], {"goal": record["goal"]}
        if future.done():
            response = future.result()
            r = response.result
            entry.update(status=GOAL_STATUS.get(response.status, str(response.status)), message=r.message,
                         final_error=r.final_error, rms_tracking_error=r.rms_tracking_error,
                         max_tracking_error=r.max_tracking_error, peak_current=r.peak_current)
        else:
            entry.update(status="unfinished", message="still running or waiting when the run ended")
        outcomes.append(entry)
    return outcomes
