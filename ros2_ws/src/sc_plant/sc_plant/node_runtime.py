"""What every node process of the system shares: parameter declaration, stop signals, run reports."""

from __future__ import annotations

import faulthandler
import math
import os
import resource
import signal
import time
from collections import Counter
from collections.abc import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from sc_interfaces.msg import RunReport
from std_srvs.srv import Trigger

from sc_plant.lockstep import DIAGNOSTICS_QOS, REPORT_QOS, TOPIC_DIAGNOSTICS, TOPIC_RUN_REPORT, to_stamp
from sc_plant.protection import FaultLatch

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def declare(node: Node, name: str, default, description: str, *, read_only: bool = False,
            low: float | None = None, high: float | None = None):
    """Declare a parameter with a typed descriptor (and a range when ``low``/``high`` are given)."""
    descriptor = ParameterDescriptor(name=name, type=_TYPES[type(default)], description=description,
                                     read_only=read_only)
    if low is not None or high is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if low is None else float(low),
                to_value=math.inf if high is None else float(high), step=0.0)]
        elif isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(
                from_value=-(2**63) if low is None else int(low), to_value=2**63 - 1 if high is None else int(high),
                step=1)]
    return node.declare_parameter(name, default, descriptor).value


class StopFlag:
    """Set by SIGINT or SIGTERM, so a node can finish its step, report and close cleanly."""

    def __init__(self) -> None:
        self.stopped = False
        signal.signal(signal.SIGINT, self._set)
        signal.signal(signal.SIGTERM, self._set)

    def _set(self, signum, frame) -> None:  # noqa: ARG002
        self.stopped = True

    def __call__(self) -> bool:
        return self.stopped


def init_process(args=None) -> StopFlag:
    """rclpy.init without rclpy's signal handlers (ours let the node report before shutting down)."""
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # SIGUSR1: every thread's stack to the log
    return StopFlag()


PROFILE_DIR_ENV = "SC_PROFILE_DIR"


def run_node(node, stop: StopFlag) -> str:
    """``node.run(stop)``; under cProfile when $SC_PROFILE_DIR is set (stats to <dir>/<node name>.prof)."""
    directory = os.environ.get(PROFILE_DIR_ENV)
    if not directory:
        return node.run(stop)
    import cProfile

    profiler = cProfile.Profile()
    try:
        return profiler.runcall(node.run, stop)
    finally:
        os.makedirs(directory, exist_ok=True)
        profiler.dump_stats(os.path.join(directory, f"{node.get_name()}.prof"))


class Counts:
    """Messages published, accepted and dropped per topic, reported at the end of a run."""

    def __init__(self) -> None:
        self.published: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.drop_reasons: Counter[str] = Counter()

    def drop(self, topic: str, reason: str) -> None:
        """Count a dropped message on ``topic`` and why."""
        self.dropped[topic] += 1
        self.drop_reasons[f"{topic}: {reason}"] += 1


class RunReporter:
    """The node's end-of-run report on /run_report (created with the node, so it is matched early).

    ``expected`` subscribers (run_system, the recorder; a node's own subscription counts too) are
    waited for before the report goes out: a participant that started late may not have been
    discovered yet at the end of a short run. None declares the ``expected_report_subscribers``
    parameter (default 0) on the node.
    """

    def __init__(self, node: Node, expected: int | None = None) -> None:
        self.node = node
        if expected is None:
            expected = declare(node, "expected_report_subscribers", 0,
                               "subscribers of /run_report to wait for before reporting", read_only=True, low=0)
        self.expected = int(expected)
        self.publisher = node.create_publisher(RunReport, TOPIC_RUN_REPORT, REPORT_QOS)

    def publish(self, counts: Counts, status: str, metrics: dict[str, float] | None = None, stamp=None,
                wait: float = 1.0, match_timeout: float = 5.0, hot=None) -> None:
        """Publish the report once ``expected`` subscribers are matched (at most ``match_timeout`` s) and
        wait (at most ``wait`` s) for them to acknowledge it. ``hot``: the node's HotLoop, whose
        ``cpu_time`` (process CPU seconds since the run's first message) goes into the metrics."""
        msg = RunReport()
        if stamp is not None:
            msg.header.stamp = stamp
        msg.node = self.node.get_name()
        msg.topics = sorted(counts.published)
        msg.published = [counts.published[t] for t in msg.topics]
        msg.input_topics = sorted(set(counts.received) | set(counts.dropped))
        msg.received = [counts.received[t] for t in msg.input_topics]
        msg.dropped = [counts.dropped[t] for t in msg.input_topics]
        msg.status = status
        metrics = dict(metrics or {})
        metrics["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # peak memory [MiB]
        if hot is not None:
            metrics["cpu_time"] = hot.cpu_time()
        metrics["cpu_affinity_mask"] = float(sum(1 << cpu for cpu in os.sched_getaffinity(0)))
        metrics["scheduling_policy"] = float(os.sched_getscheduler(0))  # os.SCHED_OTHER 0, os.SCHED_BATCH 3
        msg.metric_names = list(metrics)
        msg.metric_values = [float(v) for v in metrics.values()]
        deadline = time.monotonic() + match_timeout
        while self.publisher.get_subscription_count() < max(self.expected, 1) and time.monotonic() < deadline:
            time.sleep(0.01)  # a listener may still be discovering us
        self.publisher.publish(msg)
        self.publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=wait))
        for reason, n in counts.drop_reasons.items():
            self.node.get_logger().warning(f"dropped {n} message(s) on {reason}")


class FaultChannel:
    """A node's latched fault: trips are logged and published on /diagnostics, ``~/reset_fault`` clears.

    ``cause_remaining()`` returns why a reset must still be refused (commands not back, current
    too high), or None; ``now_ns()`` is the node's current stamp [ns] for the reports.
    """

    def __init__(self, node: Node, component: str, cause_remaining: Callable[[], str | None],
                 now_ns: Callable[[], int]) -> None:
        self.node = node
        self.name = f"{node.get_name()}: {component}"
        self.latch = FaultLatch()
        self.cause_remaining = cause_remaining
        self.now_ns = now_ns
        self.publisher = node.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS)
        self.service = node.create_service(Trigger, "~/reset_fault", self._on_reset)
        # An OK status and a log line at start: monitors see the component, and the one-off costs of the
        # first publication and of the process's first log line (~20 ms seen) are not paid in the step
        # that trips.
        self._publish(DiagnosticStatus.OK, "no fault", 0)
        node.get_logger().info(f"{component}: armed (reset with ~/reset_fault)")

    def trip(self, code: int, reason: str, stamp_ns: int) -> bool:
        """Latch a fault (a latched one is kept); True when it is new."""
        if not self.latch.trip(code, reason, stamp_ns):
            return False
        self.node.get_logger().error(f"fault at {stamp_ns / 1e9:.4f} s: {reason}")
        self._publish(DiagnosticStatus.ERROR, reason, stamp_ns)
        return True

    def _on_reset(self, request, response):  # noqa: ARG002
        if not self.latch.active:
            response.success, response.message = True, "no fault"
            return response
        why_not = self.cause_remaining()
        if why_not:
            response.success, response.message = False, why_not
            return response
        self.latch.clear()
        stamp = self.now_ns()
        self.node.get_logger().info(f"fault cleared at {stamp / 1e9:.4f} s")
        self._publish(DiagnosticStatus.OK, "fault cleared", stamp)
        response.success, response.message = True, "fault cleared"
        return response

    def _publish(self, level: bytes, message: str, stamp_ns: int) -> None:
        status = DiagnosticStatus(level=level, name=self.name, message=message, hardware_id="slider_crank_drive")
        array = DiagnosticArray(status=[status])
        array.header.stamp = to_stamp(stamp_ns)
        self.publisher.publish(array)
