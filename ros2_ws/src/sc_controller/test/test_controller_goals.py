"""The goals of a run in time (sc_controller.goals): a goal waits for its start time, starts from where the slider
is then and preempts the running one; a goal refused at its start leaves the running one be; cancels; the
scripted goals file; a motion's result is its samples' tracking by the metrics' one definition (sc_model.metrics)."""

import math

import numpy as np
import pytest
from sc_controller.config import CONTROLLER_KEY, load_config, nominal_params, position_gains
from sc_controller.goals import Goal, GoalSchedule, load_goals
from sc_controller.motion import Motion, plan
from sc_model.inverse_kinematics import crank_angle_for_slider
from sc_model.kernel import pack
from sc_model.metrics import TrackingErrors

CONFIG = load_config(CONTROLLER_KEY)
MODEL = nominal_params(CONFIG)
GAINS = position_gains({**CONFIG, "mode": "robust"})
BRANCH = 4.712
START = 0.3431  # [m] where the slider is


def _schedule() -> GoalSchedule:
    return GoalSchedule(MODEL, pack(MODEL), START, BRANCH)


def _at(schedule: GoalSchedule, time: float, slider: float = START):
    return schedule.step(time, slider, GAINS, BRANCH)


def test_a_goal_waits_for_its_start_time_then_preempts_the_running_one():
    schedule = _schedule()
    assert schedule.submit("a", Goal(target_position=0.40, duration=1.0, start_time=0.5), GAINS, BRANCH, None,
                           None) is None
    assert schedule.submit("b", Goal(target_position=0.42, duration=0.5, start_time=1.0), GAINS, BRANCH, None,
                           None) is None
    setpoint, ended = _at(schedule, 0.499)
    assert ended == [] and schedule.key is None and setpoint.position == START  # held until 0.5 s
    assert setpoint.angle == crank_angle_for_slider(START, MODEL, BRANCH) and setpoint.speed == 0.0
    setpoint, ended = _at(schedule, 0.5)
    assert ended == [] and schedule.key == "a" and setpoint.position == START and setpoint.speed == 0.0
    setpoint, _ = _at(schedule, 0.75)
    assert START < setpoint.position < 0.40 and setpoint.speed != 0.0
    setpoint, ended = _at(schedule, 1.0, slider=0.39)
    assert [(e.key, e.result.message) for e in ended] == [("a", "preempted")] and schedule.key == "b"
    assert schedule.motion.motion.start_position == 0.39  # from where the slider is at the start
    assert schedule.motion.motion.start == 1.0


def test_a_goal_refused_at_acceptance_or_at_its_start_says_why_and_leaves_the_running_one():
    schedule = _schedule()
    refused = schedule.submit("x", Goal(target_position=0.60), GAINS, BRANCH, 0.0, START)
    assert refused is not None and refused.message.startswith("refused: ") and "outside the stroke" in refused.message
    assert schedule.submit("a", Goal(target_position=0.40, duration=1.0), GAINS, BRANCH, 0.0, START) is None
    _at(schedule, 0.001)
    # Planned from where the running goal ends (0.40 m: 5 mm in 0.1 s is fine), refused from where the slider is
    # when it starts (0.28 m: 0.125 m in 0.1 s asks ~70 A).
    assert schedule.submit("b", Goal(target_position=0.405, duration=0.1, start_time=0.3), GAINS, BRANCH, 0.001,
                           START) is None
    _, ended = _at(schedule, 0.3, slider=0.28)
    assert [e.key for e in ended] == ["b"] and "predicts a peak current" in ended[0].result.message
    assert schedule.key == "a"  # still moving


NAN, INF = math.nan, math.inf
LATEST = "after the latest a ROS time stamp carries"
# Malformed MoveSlider goals (tests/test_motion.py sends one of each kind to the node): the goal's fields, what the
# refusal must name.
MALFORMED = (
    ({}, "slider position 0.0 m is outside the stroke"),  # MoveSlider.Goal() as it comes: target 0 m
    ({"target_position": 0.40, "profile": "spiral"}, "unknown profile 'spiral'"),
    ({"target_position": 0.40, "profile": "POINT_TO_POINT"}, "unknown profile 'POINT_TO_POINT'"),
    ({"target_position": 0.40, "profile": "reciprocate "}, "unknown profile 'reciprocate '"),
    ({"target_position": 0.40, "profile": "x" * 10000}, "unknown profile 'xxxx"),
    ({"target_position": NAN}, "target_position must be finite, got nan"),
    ({"target_position": INF}, "target_position must be finite, got inf"),
    ({"target_position": -INF}, "target_position must be finite, got -inf"),
    ({"target_position": 0.6}, "slider position 0.6 m is outside the stroke"),
    ({"target_position": -1e308}, "outside the stroke"),
    ({"target_position": 0.456}, "outside the stroke"),  # within 5 mm of the far dead centre
    ({"target_position": 0.40, "duration": -1.0}, "duration must be >= 0, got -1.0"),
    ({"target_position": 0.40, "duration": -5e-324}, "duration must be >= 0"),
    ({"target_position": 0.40, "duration": NAN}, "duration must be finite, got nan"),
    ({"target_position": 0.40, "duration": INF}, "duration must be finite, got inf"),
    ({"target_position": 0.40, "duration": 1e-200}, "duration must be 0 (a step) or at least 1 ms"),  # was fatal
    ({"target_position": 0.40, "duration": 5e-324}, "duration must be 0 (a step) or at least 1 ms"),  # (a zero divide)
    ({"target_position": 0.40, "duration": 1e-9}, "duration must be 0 (a step) or at least 1 ms"),
    ({"target_position": 0.40, "duration": 0.001}, "predicts a peak current"),
    ({"target_position": 0.40, "duration": 1e300}, LATEST),
    ({"target_position": 0.40, "duration": 3e9}, LATEST),
    ({"target_position": 0.40, "profile": "reciprocate"}, "a reciprocation needs a period (duration > 0)"),
    ({"target_position": 0.40, "profile": "reciprocate", "duration": -1.0}, "duration must be >= 0"),
    ({"target_position": 0.40, "profile": "reciprocate", "duration": 1e-200}, "at least 1 ms"),  # "arrived" at once
    ({"target_position": 0.40, "profile": "reciprocate", "duration": 1e300}, LATEST),
    ({"target_position": 0.40, "profile": "reciprocate", "duration": 1.0, "cycles": 2**32 - 1}, LATEST),
    ({"target_position": 0.40, "duration": 1.0, "tolerance": NAN}, "tolerance must be finite, got nan"),  # were
    ({"target_position": 0.40, "duration": 1.0, "tolerance": INF}, "tolerance must be finite, got inf"),  # accepted
    ({"target_position": 0.40, "duration": 1.0, "tolerance": -1e-3}, "tolerance must be >= 0"),  # (as 0.5 mm)
    ({"target_position": 0.40, "start_time": NAN}, "start_time must be finite, got nan"),
    ({"target_position": 0.40, "start_time": INF}, "start_time must be finite, got inf"),
    ({"target_position": 0.40, "start_time": -INF}, "start_time must be finite, got -inf"),
    ({"target_position": 0.40, "start_time": 1e300}, LATEST),
    ({"target_position": 0.40, "start_time": 3e9}, LATEST),
)


@pytest.mark.parametrize(("fields", "reason"), MALFORMED, ids=[str(i) for i in range(len(MALFORMED))])
def test_a_malformed_goal_is_refused_naming_what_is_wrong_and_changes_nothing(fields, reason):
    schedule = _schedule()
    _at(schedule, 0.5)
    for now, position in ((0.5, START), (None, None)):  # in a run, and before its first sample
        refused = schedule.submit("x", Goal(**fields), GAINS, BRANCH, now, position)
        assert refused is not None and not refused.succeeded, fields
        assert refused.message.startswith("refused: ") and reason in refused.message, (fields, refused.message[:200])
    setpoint, ended = _at(schedule, 0.501)
    assert ended == [] and schedule.pending == [] and schedule.motion is None and setpoint.position == START


def test_a_goal_at_the_limits_is_accepted():
    """What MALFORMED's rows are next to: a step, a motion of 1 ms with no stroke, a long slow move, a goal in the
    past (it starts at the next sample), a reciprocation whose last cycle ends before the clock's latest."""
    for fields in ({"target_position": 0.40}, {"target_position": START, "duration": 1e-3},
                   {"target_position": 0.40, "duration": 1e6, "tolerance": 1e-3},
                   {"target_position": 0.40, "duration": 1.0, "start_time": -5.0},
                   {"target_position": 0.40, "profile": "reciprocate", "duration": 1.0, "cycles": 2**31 - 2}):
        assert _schedule().submit("a", Goal(**fields), GAINS, BRANCH, 0.5, START) is None, fields


def test_cancels_and_a_new_run():
    schedule = _schedule()
    schedule.submit("a", Goal(target_position=0.40, duration=1.0), GAINS, BRANCH, 0.0, START)
    schedule.submit("later", Goal(target_position=0.42, duration=1.0, start_time=5.0), GAINS, BRANCH, 0.0, START)
    _at(schedule, 0.001)
    ended = schedule.cancel("later", 0.1)
    assert [(e.key, e.result.succeeded, e.result.message) for e in ended] == [
        ("later", True, "cancelled before it started")]
    assert schedule.cancel("a", 0.5) == [] and schedule.motion.cancelled  # decelerates, its result comes later
    assert schedule.cancel("nobody", 0.5) is None
    schedule.submit("c", Goal(target_position=0.42, duration=1.0, start_time=9.0), GAINS, BRANCH, 0.5, START)
    ended = schedule.clear(START, 0.37, BRANCH, "aborted: the run started again")
    assert [(e.key, e.result.message) for e in ended] == [("a", "aborted: the run started again"),
                                                           ("c", "aborted: the run started again")]
    assert schedule.motion is None and schedule.pending == [] and schedule.hold_position == START


def test_the_scripted_goals_file(tmp_path):
    path = tmp_path / "goals.yaml"
    path.write_text("- {time: 0.5, target_position: 0.4425, duration: 0.5}\n"
                    "- {time: 2, profile: reciprocate, target_position: 0.343, duration: 1, cycles: 2}\n")
    assert load_goals(path, MODEL) == [Goal("", 0.4425, 0.5, 0, 0.0, 0.5), Goal("reciprocate", 0.343, 1.0, 2, 0.0, 2.0)]
    path.write_text("- {time: 0.5, target_position: 0.4425, cycles: -1}\n")
    with pytest.raises(ValueError, match="goal 1: cycles and tolerance must be >= 0"):
        load_goals(path, MODEL)
    path.write_text("- {time: 0.5, target_position: 0.4425, tolerance: .nan}\n")
    with pytest.raises(ValueError, match="goal 1: tolerance must be finite, got nan"):
        load_goals(path, MODEL)


def test_a_motions_result_is_the_tracking_of_its_samples_as_the_recorded_series_give_it():
    """Sample by sample in the controller, from the series in analyze and the studies: the same numbers."""
    two = TrackingErrors.of(np.array([3e-3, -4e-3]), np.array([1.0, -2.5]))
    assert two.rms_tracking_error == math.sqrt((9e-6 + 16e-6) / 2) and two.max_tracking_error == 4e-3
    assert two.peak_current == 2.5 and TrackingErrors.of(np.array([]), np.array([])).rms_tracking_error == 0.0
    motion = Motion(plan("point_to_point", START, 0.40, 1.0, 0, 0.2, MODEL), 0.0, MODEL, BRANCH)
    errors, currents, result, k = [], [], None, 0
    while result is None:  # 1 kHz; the motion starts at 0.2 s: the samples before it are not its own
        time = k * 1e-3
        motion.setpoint(time)
        desired = motion.desired.position
        position, iq_ref = desired + 1e-4 * math.sin(0.37 * k), 3.0 * math.cos(0.011 * k)
        result = motion.observe(time, position, iq_ref)
        if time >= 0.2:
            errors.append(position - desired)
            currents.append(iq_ref)
        k += 1
    assert result.succeeded and result.message == "arrived" and len(errors) == 1001  # 0.2 s ... 1.2 s
    series = TrackingErrors.of(np.array(errors), np.array(currents))
    assert result.rms_tracking_error == pytest.approx(series.rms_tracking_error, rel=1e-15, abs=0.0)
    assert series.rms_tracking_error == pytest.approx(1e-4 / math.sqrt(2.0), rel=0.02)
    assert result.max_tracking_error == series.max_tracking_error == max(abs(e) for e in errors)
    assert result.peak_current == series.peak_current == max(abs(i) for i in currents)
    assert result.final_error == errors[-1]  # at its end X_d is the target
