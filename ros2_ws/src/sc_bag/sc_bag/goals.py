"""The MoveSlider goals of a recorded run: when each ran, how it ended, how well the slider tracked.

From the bag alone: the action's feedback (position_controller_node publishes one at a motion's first
sample, every 10 samples and at its last, each with the sample's stamp and the goal's id) gives each
goal's start and end; its status topic how it ended; /controller/state at every sample in between the
desired (target_position) and measured slider position and iq*. The metrics are those of the action's
result, by the same definitions (sc_model.metrics): over the samples from the first to the last, the RMS
and largest |X - X_d|, the peak |iq*|, and the final error X - X_d at the last sample.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from sc_model.metrics import TrackingErrors, final_error

from sc_bag.topics import ACTION_FEEDBACK, ACTION_STATUS

STATUS = {1: "accepted", 2: "executing", 3: "canceling", 4: "succeeded", 5: "canceled", 6: "aborted"}


class GoalSpan(NamedTuple):
    """One goal as the bag shows it (times relative to the run's first sample [s])."""

    goal_id: str  # the first 8 hex digits of its UUID
    start: float
    end: float
    status: str  # its last status: succeeded, canceled, aborted, or executing when the bag ends first


def read_goals(bag, t0: float) -> list[GoalSpan]:
    """The goals that moved the slider in ``bag`` (an sc_bag.bag_reader.Bag), in the order they started."""
    spans: dict[str, list[float]] = {}
    status: dict[str, int] = {}
    for topic, _, msg in bag.decoded([ACTION_FEEDBACK, ACTION_STATUS]):
        if topic == ACTION_FEEDBACK:
            key = bytes(msg.goal_id.uuid).hex()[:8]
            stamp = msg.feedback.stamp.sec + msg.feedback.stamp.nanosec * 1e-9 - t0
            span = spans.setdefault(key, [stamp, stamp])
            span[0], span[1] = min(span[0], stamp), max(span[1], stamp)
        else:
            for goal in msg.status_list:
                status[bytes(goal.goal_info.goal_id.uuid).hex()[:8]] = int(goal.status)
    return sorted((GoalSpan(key, a, b, STATUS.get(status.get(key, 2), "unknown")) for key, (a, b) in spans.items()),
                  key=lambda g: g.start)


def goal_metrics(goal: GoalSpan, time: np.ndarray, series: dict[str, np.ndarray]) -> dict[str, float | str]:
    """The goal's tracking over its samples [m, A] (the action result's definitions)."""
    inside = (time >= goal.start - 1e-9) & (time <= goal.end + 1e-9)
    position, desired = series["slider_position"][inside], series["target_position"][inside]
    out: dict[str, float | str] = {"goal_id": goal.goal_id, "start": goal.start, "end": goal.end,
                                   "status": goal.status}
    if position.size == 0:
        return out
    return {**out, "final_error": final_error(position[-1], desired[-1]),
            **TrackingErrors.of(position - desired, series["iq_ref"][inside]).metrics(),
            "end_position": float(desired[-1])}


def goals_markdown(name: str, goals: list[dict]) -> list[str]:
    """A table of one run's goals (no lines when it had none)."""
    if not goals:
        return []
    lines = ["", f"Goals of {name}:", "",
             "| goal | from [s] | to [s] | status | X_d at the end [m] | final error [mm] | tracking RMS [mm] | "
             "max [mm] | peak iq* [A] |", "|---|---|---|---|---|---|---|---|---|"]
    for number, g in enumerate(goals, 1):
        if "rms_tracking_error" not in g:
            lines.append(f"| {number} ({g['goal_id']}) | {g['start']:.3f} | {g['end']:.3f} | {g['status']} | – | – | "
                         "– | – | – |")
            continue
        lines.append(f"| {number} ({g['goal_id']}) | {g['start']:.3f} | {g['end']:.3f} | {g['status']} | "
                     f"{g['end_position']:.4f} | {g['final_error'] * 1e3:+.3f} | {g['rms_tracking_error'] * 1e3:.3f} | "
                     f"{g['max_tracking_error'] * 1e3:.3f} | {g['peak_current']:.2f} |")
    return lines
