"""The subscriber counts of a run, derived from who subscribes to what: for each deployment, with and without the
recorder, with a caller's own listeners (no process started)."""

from __future__ import annotations

import pytest
from sc_launch import RunOptions
from sc_launch.errors import BadArgumentError
from sc_launch.names import node_parameter_tables
from sc_launch.parameters import node_parameters
from sc_launch.topology import goal_listeners, listeners, participants, subscriber_counts

# What every publisher of a recorded run waits for: the run's readers of each topic, the recorder among them.
RECORDED = {
    "plant": {"expected_state_subscribers": 2,  # foc, recorder
              "expected_joint_subscribers": 2,  # controller, recorder
              "expected_clock_subscribers": 3,  # foc and controller (sim time), recorder
              "expected_report_subscribers": 2},  # the launcher, recorder
    "foc": {"expected_pwm_subscribers": 2, "expected_report_subscribers": 2},  # plant, recorder
    "controller": {"expected_command_subscribers": 2,  # foc, recorder
                   "expected_state_subscribers": 1,  # recorder
                   "expected_report_subscribers": 2},
    "recorder": {"expected_report_subscribers": 2},  # the launcher and its own subscription
}
UNRECORDED = {
    "plant": {"expected_state_subscribers": 1, "expected_joint_subscribers": 1, "expected_clock_subscribers": 2,
              "expected_report_subscribers": 1},
    "foc": {"expected_pwm_subscribers": 1, "expected_report_subscribers": 1},
    "controller": {"expected_command_subscribers": 1, "expected_state_subscribers": 0,
                   "expected_report_subscribers": 1},
}
DEPLOYMENTS = [{"deployment": "processes"}, {"deployment": "composed"},
               {"deployment": "composed", "recorder_placement": "own"}, {"deployment": "drive"},
               {"deployment": "drive", "recorder_placement": "own"}]


def _counts(params: dict) -> dict:
    return {node: {name: value for name, value in values.items() if name.startswith("expected_")}
            for node, values in params.items()}


@pytest.mark.parametrize("deployment", DEPLOYMENTS, ids=lambda d: "-".join(d.values()))
@pytest.mark.parametrize(("no_record", "expected"), [(False, RECORDED), (True, UNRECORDED)], ids=["recorded", "not"])
def test_each_publisher_waits_for_the_readers_of_its_topic(tmp_path, deployment, no_record, expected):
    options = RunOptions(out=str(tmp_path), no_record=no_record, **deployment)
    assert _counts(node_parameters(options, node_parameter_tables())) == expected


@pytest.mark.parametrize("deployment", DEPLOYMENTS, ids=lambda d: "-".join(d.values()))
def test_a_callers_listeners_are_waited_for_too(tmp_path, deployment):
    options = RunOptions(out=str(tmp_path), extra_listeners={"/joint_states": 1, "controller/state": 2,
                                                             "/drive/current_command": 1}, **deployment)
    counts = _counts(node_parameters(options, node_parameter_tables()))
    assert counts["plant"] == {**RECORDED["plant"], "expected_joint_subscribers": 3}
    assert counts["controller"] == {**RECORDED["controller"], "expected_state_subscribers": 3,
                                    "expected_command_subscribers": 3}
    assert counts["foc"] == RECORDED["foc"] and counts["recorder"] == RECORDED["recorder"]


def test_an_explicit_parameter_still_overrides_the_derived_count(tmp_path):
    options = RunOptions(out=str(tmp_path), param=["plant.expected_clock_subscribers=7"])
    assert node_parameters(options, node_parameter_tables())["plant"]["expected_clock_subscribers"] == 7


def test_topic_names_are_relative_to_the_runs_namespace():
    assert listeners({"/joint_states": 1, "joint_states": 1}) == {"joint_states": 2}
    assert listeners({"/axis1/joint_states": 1, "/drive/state": 1}, "/axis1") == {"joint_states": 1,
                                                                                   "drive/state": 1}


@pytest.mark.parametrize(("extra", "reason"), [
    ({"/no_such_topic": 1}, "not a topic whose publisher waits"),
    ({"/diagnostics": 1}, "not a topic whose publisher waits"),
    ({"/joint_states": 0}, "an integer >= 1, got 0"),
    ({"/joint_states": 1.0}, "an integer >= 1, got 1.0"),
    ({"/joint_states": True}, "an integer >= 1, got True"),
])
def test_a_listener_on_no_topic_of_the_run_is_refused(extra, reason):
    with pytest.raises(BadArgumentError, match=reason):
        listeners(extra)


@pytest.mark.parametrize(("recording", "expected"), [(True, 2), (False, 1)])
def test_the_goal_client_waits_for_itself_and_the_recorder_on_the_actions_topics(recording, expected):
    present = participants(recording, goals=True)
    assert goal_listeners(present, {}) == {"feedback": expected, "status": expected}
    extra = listeners({"/position_controller_node/move_slider/_action/feedback": 1})
    assert goal_listeners(present, extra) == {"feedback": expected + 1, "status": expected}


def test_without_goals_no_goal_client_listens():
    assert goal_listeners(participants(True, goals=False), {}) == {"feedback": 1, "status": 1}  # the recorder
    assert "controller" in subscriber_counts(participants(False, goals=False), {})
    assert "recorder" not in subscriber_counts(participants(False, goals=False), {})
