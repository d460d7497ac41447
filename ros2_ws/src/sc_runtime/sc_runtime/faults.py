"""A node's latched fault on ROS: trips logged and published on /diagnostics, ``~/reset_fault`` clears."""

from __future__ import annotations

from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sc_model.protection import FaultLatch
from sc_model.timing import seconds
from std_srvs.srv import Trigger

from sc_runtime.messages import to_stamp
from sc_runtime.qos import DIAGNOSTICS_QOS
from sc_runtime.topics import TOPIC_DIAGNOSTICS


class FaultChannel:
    """A node's latched fault: trips are logged and published on /diagnostics, ``~/reset_fault`` clears.

    ``cause_remaining()`` returns why a reset must still be refused (commands not back, current
    too high), or None; ``now_ns()`` is the node's current stamp [ns] for the reports. ``history``
    keeps every trip of the run with its reset, for the run report.
    """

    def __init__(self, node: Node, component: str, cause_remaining: Callable[[], str | None],
                 now_ns: Callable[[], int]) -> None:
        self.node = node
        self.name = f"{node.get_name()}: {component}"
        self.latch = FaultLatch()
        self.cause_remaining = cause_remaining
        self.now_ns = now_ns
        self.history: list[list] = []  # [tripped at [ns], reason, cleared at [ns] or None]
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
        self.history.append([stamp_ns, reason, None])
        self.node.get_logger().error(f"fault at {seconds(stamp_ns):.4f} s: {reason}")
        self._publish(DiagnosticStatus.ERROR, reason, stamp_ns)
        return True

    def report_lines(self) -> list[str]:
        """Every trip of the run: "<t> s: <reason>", with ", cleared at <t> s" once reset."""
        return [f"{seconds(at):.4f} s: {reason}" + (f", cleared at {seconds(cleared):.4f} s" if cleared is not None
                                                    else "")
                for at, reason, cleared in self.history]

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
        self.history[-1][2] = stamp
        self.node.get_logger().info(f"fault cleared at {seconds(stamp):.4f} s")
        self._publish(DiagnosticStatus.OK, "fault cleared", stamp)
        response.success, response.message = True, "fault cleared"
        return response

    def _publish(self, level: bytes, message: str, stamp_ns: int) -> None:
        status = DiagnosticStatus(level=level, name=self.name, message=message, hardware_id="slider_crank_drive")
        array = DiagnosticArray(status=[status])
        array.header.stamp = to_stamp(stamp_ns)
        self.publisher.publish(array)
