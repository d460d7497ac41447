"""Parameters of the nodes: one table of specs per node, used to declare them and to check values.

A node declares every parameter from its :class:`Spec` (typed descriptor, range, description,
read-only where a change mid-run would be meaningless). The same table lets a launcher refuse a
bad value before any node starts (:func:`check_value`), with the reason a node would give, and
checks the node's changes while it runs (:class:`RuntimeParameters`).
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult

if TYPE_CHECKING:
    from rclpy.parameter import Parameter

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
_TYPE_NAMES = {bool: "a bool", int: "an integer", float: "a double", str: "a string",
               tuple: "an array of doubles"}


def as_value(spec_type: type, value: object) -> object:
    """A ROS parameter's ``value`` in the spec's type where ROS gives another form of it: an integer for a
    double, a list or array.array (or an integer array) for an array of doubles (a tuple of floats)."""
    if spec_type is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec_type is tuple and isinstance(value, (list, tuple, array.array)) and \
            all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return tuple(float(v) for v in value)
    return value


@dataclass(frozen=True)
class Spec:
    """One parameter of a node: its default (whose type is the parameter's), unit-bearing description,
    whether it may change while running, and its range (inclusive) or allowed strings."""

    name: str
    default: bool | int | float | str | tuple[float, ...]
    description: str
    read_only: bool = False
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] | None = None

    @property
    def type(self) -> type:
        return type(self.default)


def check_value(spec: Spec, value: object) -> str | None:
    """Why ``value`` is not acceptable for ``spec`` (type, finiteness, range, choices), or None (an array of
    doubles: every element's)."""
    value = as_value(spec.type, value)
    if type(value) is not spec.type:
        return f"must be {_TYPE_NAMES[spec.type]}, got {value!r}"
    if spec.type is tuple:
        for element in value:
            reason = check_value(Spec(spec.name, 0.0, spec.description, low=spec.low, high=spec.high), element)
            if reason:
                return f"element {reason}"
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return f"must be finite, got {value}"
    if spec.low is not None and value < spec.low:
        return f"must be >= {spec.low:g}, got {value}"
    if spec.high is not None and value > spec.high:
        return f"must be <= {spec.high:g}, got {value}"
    if spec.choices is not None and value not in spec.choices:
        return f"must be one of {', '.join(spec.choices)}, got {value!r}"
    return None


def descriptor(spec: Spec) -> ParameterDescriptor:
    """The ROS parameter descriptor of ``spec``."""
    text = spec.description + (f" (one of: {', '.join(spec.choices)})" if spec.choices else "")
    if spec.type is tuple:  # an empty array has no ROS type: typed by its value (checked by check_value)
        return ParameterDescriptor(name=spec.name, description=text, read_only=spec.read_only, dynamic_typing=True)
    out = ParameterDescriptor(name=spec.name, type=_TYPES[spec.type], description=text, read_only=spec.read_only)
    if spec.low is not None or spec.high is not None:
        if spec.type is float:
            out.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if spec.low is None else float(spec.low),
                to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
        elif spec.type is int:
            out.integer_range = [IntegerRange(
                from_value=-(2**63) if spec.low is None else int(spec.low),
                to_value=2**63 - 1 if spec.high is None else int(spec.high), step=1)]
    return out


def _ros_default(spec: Spec) -> object:
    return list(spec.default) if spec.type is tuple else spec.default


def declare_all(node, specs: list[Spec]) -> dict:
    """Declare every parameter of ``specs`` on ``node``; return name -> value (overrides applied).

    Raises ValueError naming the parameter when a start-up value is refused by its spec.
    """
    values = {}
    overrides = getattr(node, "_parameter_overrides", {})  # rclpy's start-up values (--ros-args -p, params files)
    for spec in specs:
        if spec.name in overrides:  # checked here first: our reason, not rclpy's descriptor message
            reason = check_value(spec, overrides[spec.name].value)
            if reason:
                raise ValueError(f"{spec.name} {reason}")
        value = as_value(spec.type, node.declare_parameter(spec.name, _ros_default(spec), descriptor(spec)).value)
        reason = check_value(spec, value)
        if reason:
            raise ValueError(f"{spec.name} {reason}")
        values[spec.name] = value
    return values


def declare(node, name: str, default, description: str, *, read_only: bool = False,
            low: float | None = None, high: float | None = None):
    """Declare one parameter with a typed descriptor (and a range when ``low``/``high`` are given)."""
    return declare_all(node, [Spec(name, default, description, read_only, low, high)])[name]


# What every component has: the report's listeners (declared by RunReporter) and rclpy's own use_sim_time.
REPORT_SUBSCRIBERS = Spec("expected_report_subscribers", 0, "subscribers of /run_report to wait for before reporting",
                          read_only=True, low=0)
COMMON_SPECS = (REPORT_SUBSCRIBERS, Spec("use_sim_time", False, "follow /clock (rclpy's own parameter)"))


def specs_from_file(defaults: dict, runtime: dict, settings: dict, source: str,
                    other: Callable[[str, object], Spec | None] | None = None) -> list[Spec]:
    """The specs of a node's parameters in the order of its parameter file ``defaults`` (name -> value):
    ``runtime`` and ``settings`` map a name to (description, low, high), changeable while running (doubles, or switches)
    or read-only; ``other(name, default)`` gives the spec of any other name it knows, else None. The
    parameters every component has (COMMON_SPECS) are left out; a name nobody knows (a typo in ``source``)
    raises ValueError."""
    common = {spec.name for spec in COMMON_SPECS}
    specs = []
    for name, default in defaults.items():
        if name in common:
            continue
        if name in runtime:
            text, low, high = runtime[name]
            specs.append(Spec(name, _typed(default), text, False, low, high))
        elif name in settings:
            text, low, high = settings[name]
            specs.append(Spec(name, tuple(default) if isinstance(default, list) else default, text, True, low, high))
        elif other is not None and (spec := other(name, default)) is not None:
            specs.append(spec)
        else:
            raise ValueError(f"{source}: {name} is not a parameter")
    return specs


def _typed(default: object) -> object:
    """A run-time parameter's default from its file: a switch, a double, or an array of doubles."""
    if isinstance(default, bool):
        return default
    if isinstance(default, list):
        return tuple(float(v) for v in default)
    return float(default)


def specs_by_name(specs: list[Spec]) -> dict[str, Spec]:
    """name -> Spec."""
    return {spec.name: spec for spec in specs}


class RuntimeParameters:
    """A node's on-set-parameters callback from its spec table (``node.add_on_set_parameters_callback(...)``).

    A request (one parameter or several set atomically) is refused as a whole, and nothing changes, when
    a name is read-only or unknown ("X cannot change while running"), when a value is refused by its spec
    (:func:`check_value`: type, an integer taken for a double, finiteness, range, choices), or when
    ``check`` raises ValueError for the whole setting: the run-time values in force with the request's
    changes (name -> value, in the specs' units); its message is the reason. Otherwise ``apply(changes)``
    is called with exactly the request's changes (name -> value, doubles as float), and they are in force.
    """

    def __init__(self, specs: Sequence[Spec], values: Mapping[str, Any], apply: Callable[[dict[str, Any]], None],
                 check: Callable[[dict[str, Any]], None] | None = None) -> None:
        """``specs``: the node's table (its read-only ones cannot change); ``values``: name -> value at start
        (every changeable name); ``apply``: the node takes the accepted changes; ``check``: the whole setting."""
        self.specs = {spec.name: spec for spec in specs if not spec.read_only}
        self.values: dict[str, Any] = {name: values[name] for name in self.specs}  # in force
        self.apply = apply
        self.check = check

    def __call__(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        """Check the requested ``parameters``; apply them all, or none."""
        changes: dict[str, Any] = {}
        for param in parameters:
            spec = self.specs.get(param.name)
            if spec is None:
                return SetParametersResult(successful=False, reason=f"{param.name} cannot change while running")
            reason = check_value(spec, param.value)
            if reason:
                return SetParametersResult(successful=False, reason=f"{param.name} {reason}")
            changes[param.name] = as_value(spec.type, param.value)
        if self.check is not None:
            try:
                self.check({**self.values, **changes})
            except ValueError as error:
                return SetParametersResult(successful=False, reason=str(error))
        self.apply(changes)
        self.values.update(changes)
        return SetParametersResult(successful=True)
