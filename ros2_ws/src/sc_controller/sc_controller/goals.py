"""The MoveSlider goals of a run in time: where the slider holds, the motion running, the goals waiting.

Pure Python, no ROS: position_controller_node maps its action server's goal handles onto a
:class:`GoalSchedule`, and the reference loop (sc_system.reference_loop) drives the same schedule
with scripted goals, so a run with goals is the same in both, sample for sample.

A goal is checked when it comes (refused at once, with the reason) and starts at the first sample at
or after its ``start_time`` (0: the next sample): it is planned again from the slider's measured
position at that sample, and preempts the motion running then. Everything happens at samples, so a
lock-step run whose goals were all sent before it started is deterministic.
"""

from __future__ import annotations

from typing import NamedTuple

from sc_model.inverse_kinematics import crank_angle_for_slider

from sc_controller.motion import Motion, MotionResult, plan, predicted_peak_current


class Goal(NamedTuple):
    """A MoveSlider goal's fields (units as in sc_interfaces/action/MoveSlider.action)."""

    profile: str = ""
    target_position: float = 0.0  # [m]
    duration: float = 0.0  # [s]
    cycles: int = 0
    tolerance: float = 0.0  # [m]
    start_time: float = 0.0  # [s] of simulated time


class Ended(NamedTuple):
    """A goal that ended at a sample (or was refused, preempted, cancelled): its key and result."""

    key: object
    result: MotionResult


class Setpoint(NamedTuple):
    """What the law tracks at a sample."""

    position: float  # desired slider position X_d [m]
    angle: float  # theta_d [rad]
    speed: float  # d theta_d / dt [rad/s]
    acceleration: float  # d2 theta_d / dt2 [rad/s^2]


def refused(reason: str) -> MotionResult:
    """The result of a goal refused before it moved anything."""
    return MotionResult(False, 0.0, 0.0, 0.0, 0.0, f"refused: {reason}")


def _reason(error: Exception) -> str:
    """Why a plan failed: a check's ValueError says it; an arithmetic error of a value no check foresaw is named
    (the goal is refused all the same: no goal ends the node)."""
    return str(error) if isinstance(error, ValueError) else f"{type(error).__name__}: {error}"


class GoalSchedule:
    """The slider's commanded motion, sample by sample. ``model``/``packed``: the nominal PlantParams and
    their packed form (sc_model.kernel.pack)."""

    def __init__(self, model, packed, hold_position: float, branch_angle: float) -> None:
        self.model, self.packed = model, packed
        self.motion: Motion | None = None
        self.key: object = None  # the running goal's
        self.pending: list[tuple[float, int, object, Goal]] = []  # (start [s], order, key, goal), sorted
        self._order = 0
        self.hold(hold_position, branch_angle)

    def hold(self, position: float, branch_angle: float) -> None:
        """Hold the slider at ``position`` [m] when no motion runs (theta_d from eqn 83 on the present branch)."""
        self.hold_position = float(position)
        self.hold_angle = crank_angle_for_slider(self.hold_position, self.model, branch_angle)

    def _plan(self, goal: Goal, position: float, start: float, gains, branch_angle: float):
        """The goal's trajectory from ``position`` [m] at ``start`` [s]; ValueError with the reason if refused."""
        trajectory = plan(goal.profile, position, goal.target_position, goal.duration, goal.cycles,
                          goal.start_time, self.model, goal.tolerance)
        trajectory = trajectory._replace(start=start)
        peak = predicted_peak_current(trajectory, self.model, self.packed, gains, branch_angle)
        if not peak <= gains.current_limit:  # (nan: refused too)
            raise ValueError(f"the nominal model predicts a peak current of {peak:.2f} A along this motion, "
                             f"beyond current_limit {gains.current_limit:g} A (a longer duration)")
        return trajectory

    def submit(self, key: object, goal: Goal, gains, branch_angle: float, now: float | None,
               position: float | None) -> MotionResult | None:
        """A goal comes at ``now`` [s] (the last sample's time, None before any) with the slider at ``position``
        [m]: None if accepted (it waits for its start), else the refusal's result."""
        now = 0.0 if now is None else now
        later = goal.start_time > now
        expected = (self.motion.target_position if self.motion is not None else self.hold_position) if later \
            else (self.hold_position if position is None else position)
        try:
            self._plan(goal, expected, max(goal.start_time, now), gains, branch_angle)
        except (ValueError, ArithmeticError) as error:
            return refused(_reason(error))
        self.pending.append((goal.start_time, self._order, key, goal))
        self._order += 1
        self.pending.sort(key=lambda entry: entry[:2])
        return None

    def step(self, time: float, slider: float, gains, branch_angle: float) -> tuple[Setpoint, list[Ended]]:
        """At the sample ``time`` [s] with the slider at ``slider`` [m]: start the goals due, then the setpoint."""
        ended: list[Ended] = []
        while self.pending and self.pending[0][0] <= time:
            _, _, key, goal = self.pending.pop(0)
            try:
                trajectory = self._plan(goal, slider, time, gains, branch_angle)
            except (ValueError, ArithmeticError) as error:
                ended.append(Ended(key, refused(_reason(error))))
                continue
            if self.motion is not None:
                ended.append(Ended(self.key, self.motion.abort(slider, "preempted")))
            self.motion, self.key = Motion(trajectory, goal.tolerance, self.model, branch_angle), key
        if self.motion is None:
            return Setpoint(self.hold_position, self.hold_angle, 0.0, 0.0), ended
        crank = self.motion.setpoint(time)
        return Setpoint(self.motion.desired.position, crank.angle, crank.speed, crank.acceleration), ended

    def observe(self, time: float, slider: float, iq_ref: float, branch_angle: float) -> list[Ended]:
        """What the sample did: the running goal's result when it is over (the slider then holds)."""
        if self.motion is None:
            return []
        result = self.motion.observe(time, slider, iq_ref)
        return [] if result is None else [self._end(result, branch_angle)]

    def cancel(self, key: object, time: float) -> list[Ended] | None:
        """Cancel a goal: the running one decelerates and holds (its result comes when it has stopped), a
        waiting one ends now. None if the goal is neither."""
        if key == self.key and self.motion is not None:
            self.motion.cancel(time)
            return []
        for entry in self.pending:
            if entry[2] == key:
                self.pending.remove(entry)
                return [Ended(key, MotionResult(True, 0.0, 0.0, 0.0, 0.0, "cancelled before it started"))]
        return None

    def clear(self, position: float, slider: float | None, branch_angle: float, reason: str) -> list[Ended]:
        """End every goal (a new run): the running and the waiting ones abort with ``reason``; hold ``position``."""
        ended = [Ended(key, MotionResult(False, 0.0, 0.0, 0.0, 0.0, reason)) for _, _, key, _ in self.pending]
        self.pending = []
        if self.motion is not None:
            result = self.motion.abort(self.motion.desired.position if slider is None else slider, reason)
            ended.insert(0, Ended(self.key, result))
            self.motion, self.key = None, None
        self.hold(position, branch_angle)
        return ended

    def _end(self, result: MotionResult, branch_angle: float) -> Ended:
        """Hold where the motion ended (its target when it arrived, else the last setpoint)."""
        motion, key = self.motion, self.key
        self.motion, self.key = None, None
        self.hold(motion.target_position if result.succeeded else motion.desired.position, branch_angle)
        return Ended(key, result)


GOAL_KEYS = {"time": float, "profile": str, "target_position": float, "duration": float, "cycles": int,
             "tolerance": float}


def load_goals(path, model) -> list[Goal]:
    """A scripted goals file (YAML: a list of mappings, each ``time`` [s of simulated time] and the goal's
    fields) as Goals starting at their times; ValueError with one line naming the file, the entry and the
    reason. ``model``: the nominal PlantParams that the targets are checked against (the stroke)."""
    from sc_runtime.cli import read_yaml

    entries = read_yaml(path)
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{path}: a list of goals expected (each: time, then the goal's fields)")
    goals = []
    for number, entry in enumerate(entries, 1):
        where = f"{path}: goal {number}"
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: a mapping expected (time, target_position, ...), got {entry!r}")
        unknown = sorted(set(entry) - set(GOAL_KEYS))
        if unknown:
            raise ValueError(f"{where}: unknown key {unknown[0]!r} (one of {', '.join(GOAL_KEYS)})")
        for key in ("time", "target_position"):
            if key not in entry:
                raise ValueError(f"{where}: {key} missing")
        values = {}
        for key, value in entry.items():
            kind = GOAL_KEYS[key]
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, kind) or isinstance(value, bool):
                raise ValueError(f"{where}: {key} must be a {'number' if kind is float else kind.__name__}, "
                                 f"got {value!r}")
            values[key] = value
        if values.get("cycles", 0) < 0 or values.get("tolerance", 0.0) < 0.0:
            raise ValueError(f"{where}: cycles and tolerance must be >= 0")
        start = values.pop("time")
        if not (start >= 0.0 and start < float("inf")):
            raise ValueError(f"{where}: time must be a finite number >= 0, got {start}")
        goal = Goal(**values, start_time=start)
        try:
            plan(goal.profile, goal.target_position, goal.target_position, goal.duration, goal.cycles, start, model,
                 goal.tolerance)
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from None
        goals.append(goal)
    return goals
