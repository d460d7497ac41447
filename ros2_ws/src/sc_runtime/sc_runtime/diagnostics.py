"""A component's live status on /diagnostics, in the form diagnostic_aggregator and Foxglove read.

One DiagnosticStatus per node (name = the node's fully qualified name, hardware_id
``slider_crank_drive``), published every PERIOD of wall time by the runtime and at once on a
change (a trip, a reset, the start, the end): its level (OK, WARN while it waits to start or when
it dropped messages in the last period, ERROR while a fault is latched or when its run failed),
a message, and key-values: the state, each input topic's messages received and dropped and its
rate over the last period, and the node's own figures (fault code and reason, loop rate, peak
current, lock-step waits, ...). The header's stamp is the node's simulated time (its last sample's).

The publisher is a hot one (sc_runtime.hot): the readers in the node's process (the position controller's
drive-fault listener, a recorder beside it) get a status at once from its inbox, not through the middleware, whose
reliable in-order delivery held a trip's status behind the repair of a start-up status lost in discovery (the next
heartbeat, up to 50 ms: a composed controller heard a trip at a run's start 25-40 ms late, and its estimates wound
up meanwhile); through the middleware while a reader elsewhere is matched. A lifecycle cleanup keeps it.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from sc_runtime.cdr import encode_diagnostic_status
from sc_runtime.hot import HotPublisher
from sc_runtime.qos import DIAGNOSTICS_QOS, NO_PUBLISHER_EVENTS
from sc_runtime.topics import TOPIC_DIAGNOSTICS

PERIOD = 1.0  # [s] of wall time between two publications
HARDWARE_ID = "slider_crank_drive"
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
# What makes a run's case (the plant's uncertainties), as the plant's status names them: the analysis of a bag
# reads the case from there when the bag missed the plant's parameter declarations.
CASE_KEYS = {"load_mass": "load mass [kg]", "external_force": "external force [N]"}


def _text(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


class Diagnostics:
    """The publisher of one component's status (see the module docstring)."""

    def __init__(self, component) -> None:
        self.component = component
        self.publisher = HotPublisher(component.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, DIAGNOSTICS_QOS,
                                                                 event_callbacks=NO_PUBLISHER_EVENTS),
                                      0, (component.get_namespace(), component.get_name()))
        self.published = 0
        self._due = 0.0
        self._last_time = time.monotonic()
        self._last_received: dict[str, int] = {}
        self._last_dropped: dict[str, int] = {}
        self._names: dict[str, str] = {}  # a topic -> its resolved name (/axis1/drive/pwm_command)

    def publish_if_due(self, now: float) -> bool:
        """Publish when PERIOD has passed since the last publication (the runtime calls this); True if it did."""
        if now < self._due:
            return False
        self.publish(now)
        return True

    def publish(self, now: float | None = None) -> None:
        """Publish the component's status now (and the next one PERIOD later)."""
        if not self.publisher.attached:  # (not wired to this process's readers yet: at the runtime's first look)
            self._due = 0.0
            return
        now = time.monotonic() if now is None else now
        self._due = now + PERIOD
        component, counts = self.component, self.component.counts
        elapsed = max(now - self._last_time, 1e-9)
        level, message = component.diagnostic_state()
        values: dict[str, object] = {"state": component.run_state()}
        dropped_lately = False
        for topic in sorted(set(counts.received) | set(counts.dropped)):
            received, dropped = counts.received[topic], counts.dropped[topic]
            name = self._names.get(topic)
            if name is None:  # (rclpy's resolution, ~2 us, once per topic)
                name = self._names[topic] = component.resolve_topic_name(topic)
            values[f"{name} received"] = received
            values[f"{name} dropped"] = dropped
            values[f"{name} rate [1/s]"] = (received - self._last_received.get(topic, 0)) / elapsed
            dropped_lately |= dropped > self._last_dropped.get(topic, 0)
            self._last_received[topic], self._last_dropped[topic] = received, dropped
        values["requests refused"] = component.refused_requests
        values.update(component.diagnostic_values(elapsed))
        if hasattr(component, "lifecycle_values"):  # a managed component (sc_runtime.managed)
            values.update(component.lifecycle_values())
        if dropped_lately and level == OK:
            level, message = WARN, f"{message}; dropped messages in the last {elapsed:.1f} s"
        self._last_time = now
        stamp = component.report_stamp()
        sec, nanosec = (stamp.sec, stamp.nanosec) if stamp is not None else (0, 0)
        self.publisher.publish(encode_diagnostic_status(  # (the bytes rclpy would make of the message, ~10x faster)
            sec, nanosec, ord(level), component.get_fully_qualified_name().lstrip("/"), message, HARDWARE_ID,
            [(key, _text(value)) for key, value in values.items()]))
        self.published += 1
