"""A node's latched fault on ROS: trips logged and on /diagnostics at once, ``~/reset_fault`` clears."""

from __future__ import annotations

from collections.abc import Callable

from sc_model.protection import FaultLatch
from sc_model.timing import seconds
from std_srvs.srv import Trigger

from sc_runtime.diagnostics import ERROR


class FaultChannel:
    """A component's latched fault: trips are logged and on /diagnostics at once, ``~/reset_fault`` clears.

    ``cause_remaining()`` returns why a reset must still be refused (commands not back, current
    too high), or None; ``now_ns()`` is the node's current stamp [ns] for the reports. ``history``
    keeps every trip of the run with its reset, for the run report.
    """

    def __init__(self, node, component: str, cause_remaining: Callable[[], str | None],
                 now_ns: Callable[[], int]) -> None:
        self.node = node  # a Component: its diagnostics carry the fault
        self.component = component
        self.latch = FaultLatch()
        self.cause_remaining = cause_remaining
        self.now_ns = now_ns
        self.history: list[list] = []  # [tripped at [ns], reason, cleared at [ns] or None]
        self.service = node.create_service(Trigger, "~/reset_fault", self._on_reset)
        # A log line at start: the one-off cost of the process's first log line (~20 ms seen) is not paid in
        # the step that trips.
        node.get_logger().info(f"{component}: armed (reset with ~/reset_fault)")

    def trip(self, code: int, reason: str, stamp_ns: int) -> bool:
        """Latch a fault (a latched one is kept); True when it is new."""
        if not self.latch.trip(code, reason, stamp_ns):
            return False
        self.history.append([stamp_ns, reason, None])
        self.node.get_logger().error(f"fault at {seconds(stamp_ns):.4f} s: {reason}")
        self.node.diagnostics.publish()
        return True

    def diagnostic_state(self) -> tuple[bytes, str] | None:
        """(ERROR, the reason) while a fault is latched, else None."""
        return (ERROR, f"{self.component}: {self.latch.reason}") if self.latch.active else None

    def diagnostic_values(self) -> dict[str, object]:
        """The fault's key-values: code, reason, trips so far."""
        return {"fault": self.latch.code, "fault reason": self.latch.reason or "none", "trips": len(self.history)}

    def report_lines(self) -> list[str]:
        """Every trip of the run: "<t> s: <reason>", with ", cleared at <t> s" once reset."""
        return [f"{seconds(at):.4f} s: {reason}" + (f", cleared at {seconds(cleared):.4f} s" if cleared is not None
                                                    else "")
                for at, reason, cleared in self.history]

    def _on_reset(self, request, response):  # noqa: ARG002
        if self.node.finished:  # (a managed node finalized, or a run at its end): no run left to reset a fault in
            response.success, response.message = False, "the node's run is over: nothing to reset"
            return response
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
        self.node.diagnostics.publish()
        response.success, response.message = True, "fault cleared"
        return response
