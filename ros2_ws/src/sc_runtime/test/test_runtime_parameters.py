"""Run-time parameter changes from a node's spec table (sc_runtime.parameters.RuntimeParameters): a request
is refused as a whole, with the reason, by name (read-only, unknown), by value (type, finiteness, range,
choices) or by the whole-setting check; else the node's apply takes exactly its changes."""

from __future__ import annotations

import math

import pytest
import rclpy
from rclpy.parameter import Parameter
from sc_runtime.parameters import RuntimeParameters, Spec, declare_all

SPECS = [
    Spec("mass", 1.0, "a mass [kg]", low=0.0, high=100.0),
    Spec("force", 0.0, "a force [N] (no range: finite only)"),
    Spec("mode", "robust", "the law", choices=("robust", "adaptive")),
    Spec("steps", 4, "sub-steps [-]", low=1, high=10),
    Spec("rate", 1000.0, "a rate [Hz]", read_only=True, low=1.0),
]
START = {"mass": 1.0, "force": 0.0, "mode": "robust", "steps": 4, "rate": 1000.0}


def _check(values: dict) -> None:
    """The whole setting: |force| at most 10 N per kg of mass."""
    if abs(values["force"]) > 10.0 * values["mass"]:
        raise ValueError(f"force must be within 10 N/kg x mass {values['mass']:g} kg, got {values['force']}")


class _Node:
    """What a node keeps: the changes each accepted request applied."""

    def __init__(self, check=_check) -> None:
        self.applied: list[dict] = []
        self.runtime = RuntimeParameters(SPECS, START, self.applied.append, check)

    def request(self, *pairs: tuple[str, object]):
        return self.runtime([Parameter(name, value=value) for name, value in pairs])


# (request, its reason): refused, nothing applied.
REFUSED = [
    ([("rate", 500.0)], "rate cannot change while running"),  # read-only
    ([("nobody", 1.0)], "nobody cannot change while running"),  # unknown
    ([("use_sim_time", True)], "use_sim_time cannot change while running"),  # not in the table
    ([("mass", "heavy")], "mass must be a double, got 'heavy'"),
    ([("mass", True)], "mass must be a double, got True"),  # a bool is no number
    ([("mass", [1.0, 2.0])], "mass must be a double, got [1.0, 2.0]"),
    ([("mass", None)], "mass must be a double, got None"),  # an undeclare
    ([("mass", math.nan)], "mass must be finite, got nan"),
    ([("force", math.inf)], "force must be finite, got inf"),
    ([("force", -math.inf)], "force must be finite, got -inf"),
    ([("mass", -1.0)], "mass must be >= 0, got -1.0"),
    ([("mass", 100.5)], "mass must be <= 100, got 100.5"),
    ([("steps", 0)], "steps must be >= 1, got 0"),
    ([("steps", 2.0)], "steps must be an integer, got 2.0"),  # a double for an integer: no
    ([("mode", "fuzzy")], "mode must be one of robust, adaptive, got 'fuzzy'"),
    ([("mode", 3)], "mode must be a string, got 3"),
    ([("force", 20.0)], "force must be within 10 N/kg x mass 1 kg, got 20.0"),  # the whole-setting check
    # Several at once: one bad member refuses them all (the first refusal is the reason).
    ([("mass", 2.0), ("mode", "fuzzy")], "mode must be one of robust, adaptive, got 'fuzzy'"),
    ([("mode", "adaptive"), ("rate", 1.0)], "rate cannot change while running"),
    ([("force", 8.0), ("mass", 0.5)], "force must be within 10 N/kg x mass 0.5 kg, got 8.0"),  # each alone passes
]

# (request, the changes applied): accepted.
ACCEPTED = [
    ([("mass", 2.5)], {"mass": 2.5}),
    ([("mass", 3)], {"mass": 3.0}),  # an integer for a double, taken as a double (as declare_all does)
    ([("mass", 0.0)], {"mass": 0.0}),  # the range is inclusive
    ([("mass", 100.0)], {"mass": 100.0}),
    ([("force", -10.0)], {"force": -10.0}),  # at the whole-setting check's bound
    ([("mode", "adaptive")], {"mode": "adaptive"}),
    ([("steps", 10)], {"steps": 10}),
    ([("mass", 1.0)], {"mass": 1.0}),  # the value in force: still a change the node is told of
    ([("mass", 2.0), ("force", 15.0)], {"mass": 2.0, "force": 15.0}),  # together: force 15 alone is refused
    ([("mode", "adaptive"), ("steps", 2), ("mass", 4.0)], {"mode": "adaptive", "steps": 2, "mass": 4.0}),
]


@pytest.mark.parametrize(("request_", "reason"), REFUSED, ids=[r for _, r in REFUSED])
def test_a_refused_request_changes_nothing(request_, reason):
    node = _Node()
    result = node.request(*request_)
    assert not result.successful and result.reason == reason
    assert node.applied == [] and node.runtime.values == {k: v for k, v in START.items() if k != "rate"}


@pytest.mark.parametrize(("request_", "changes"), ACCEPTED, ids=[str(c) for _, c in ACCEPTED])
def test_an_accepted_request_is_applied_with_exactly_its_changes(request_, changes):
    node = _Node()
    result = node.request(*request_)
    assert result.successful and result.reason == ""
    assert node.applied == [changes]
    assert all(type(node.applied[0][name]) is type(START[name]) for name in changes)  # the spec's type
    assert node.runtime.values == {**{k: v for k, v in START.items() if k != "rate"}, **changes}


def test_the_whole_setting_check_sees_the_values_in_force():
    node = _Node()
    assert not node.request(("force", 15.0)).successful  # 15 N > 10 N/kg x 1 kg
    assert node.request(("mass", 2.0)).successful
    assert node.request(("force", 15.0)).successful  # now within 10 N/kg x 2 kg
    refused = node.request(("mass", 1.0))  # would leave the force in force beyond the bound
    assert not refused.successful and refused.reason == "force must be within 10 N/kg x mass 1 kg, got 15.0"
    assert node.applied == [{"mass": 2.0}, {"force": 15.0}]
    assert node.runtime.values["mass"] == 2.0 and node.runtime.values["force"] == 15.0


def test_without_a_whole_setting_check_the_specs_alone_decide():
    node = _Node(check=None)
    assert node.request(("force", 1e6)).successful and node.applied == [{"force": 1e6}]
    assert node.request(("force", math.nan)).reason == "force must be finite, got nan"
    assert node.applied == [{"force": 1e6}]


def test_a_whole_setting_check_that_raises_another_error_is_not_a_refusal():
    def broken(values: dict) -> None:
        raise KeyError("a bug of the node, not a bad value")

    node = _Node(check=broken)
    with pytest.raises(KeyError):
        node.request(("mass", 2.0))
    assert node.applied == [] and node.runtime.values["mass"] == 1.0


def test_on_a_real_node_through_its_parameters():
    """rclpy's own checks of the descriptors come first (read-only, type, range); ours decide the rest."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("runtime_parameters_test", context=context)
        try:
            values = declare_all(node, SPECS)
            applied: list[dict] = []
            node.add_on_set_parameters_callback(RuntimeParameters(SPECS, values, applied.append, _check))
            assert node.set_parameters([Parameter("mass", value=2.0)])[0].successful
            atomic = node.set_parameters_atomically([Parameter("mode", value="adaptive"),
                                                     Parameter("force", value=1e6)])
            assert not atomic.successful and atomic.reason == "force must be within 10 N/kg x mass 2 kg, got 1000000.0"
            choice = node.set_parameters([Parameter("mode", value="fuzzy")])[0]
            assert not choice.successful and choice.reason == "mode must be one of robust, adaptive, got 'fuzzy'"
            assert not node.set_parameters([Parameter("use_sim_time", value=True)])[0].successful
            assert not node.set_parameters([Parameter("rate", value=5.0)])[0].successful  # read-only (rclpy's)
            assert not node.set_parameters([Parameter("mass", value=-1.0)])[0].successful  # range (rclpy's)
            assert applied == [{"mass": 2.0}]
            assert [node.get_parameter(name).value for name in ("mass", "force", "mode")] == [2.0, 0.0, "robust"]
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
