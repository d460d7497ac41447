"""What a node did during a run: message counts per topic and the end-of-run report on /run_report."""

from __future__ import annotations

import os
import resource
import time
from collections import Counter

import rclpy
from rclpy.node import Node
from sc_interfaces.msg import RunReport

from sc_runtime.parameters import REPORT_SUBSCRIBERS, declare_all
from sc_runtime.qos import NO_PUBLISHER_EVENTS, REPORT_QOS
from sc_runtime.topics import TOPIC_RUN_REPORT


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
    """The node's end-of-run report on /run_report (the publisher is created with the node, so it is
    matched early).

    ``expected`` subscribers (run_system, the recorder; a node's own subscription counts too) are
    waited for before the report goes out: a participant that started late may not have been
    discovered yet at the end of a short run. Nothing blocks: :meth:`prepare` builds the report,
    the runtime calls :meth:`try_send` until it has gone out (matched, or ``match_timeout`` passed)
    and :meth:`wait_acked` once, at the end of the process. None declares the
    ``expected_report_subscribers`` parameter (default 0) on the node.
    """

    def __init__(self, node: Node, expected: int | None = None, match_timeout: float = 5.0) -> None:
        self.node = node
        if expected is None:
            expected = declare_all(node, [REPORT_SUBSCRIBERS])[REPORT_SUBSCRIBERS.name]
        self.expected = int(expected)
        self.match_timeout = match_timeout
        self.publisher = node.create_publisher(RunReport, TOPIC_RUN_REPORT, REPORT_QOS,
                                               event_callbacks=NO_PUBLISHER_EVENTS)
        self.message: RunReport | None = None
        self.sent = False
        self._deadline = 0.0
        self._drop_reasons: Counter[str] = Counter()

    def prepare(self, counts: Counts, status: str, metrics: dict[str, float], stamp=None,
                faults: list[str] | None = None, cpu_time: float | None = None) -> None:
        """Build the report: counts per topic, ``status`` ("ok" or the error that ended the run), the
        node's ``metrics`` (SI units) and the process's, the fault history. ``cpu_time``: process CPU
        seconds since the run's first hot message."""
        msg = RunReport()
        if stamp is not None:
            msg.header.stamp = stamp
        msg.node = self.node.get_name()
        name = self.node.resolve_topic_name  # the counts are kept by the topics' relative names
        msg.topics = sorted(counts.published)
        msg.published = [counts.published[t] for t in msg.topics]
        msg.input_topics = sorted(set(counts.received) | set(counts.dropped))
        msg.received = [counts.received[t] for t in msg.input_topics]
        msg.dropped = [counts.dropped[t] for t in msg.input_topics]
        msg.topics, msg.input_topics = [name(t) for t in msg.topics], [name(t) for t in msg.input_topics]
        msg.status = status
        msg.faults = list(faults or [])
        metrics = dict(metrics)
        metrics["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # peak memory [MiB]
        if cpu_time is not None:
            metrics["cpu_time"] = cpu_time
        metrics["cpu_affinity_mask"] = float(sum(1 << cpu for cpu in os.sched_getaffinity(0)))
        metrics["scheduling_policy"] = float(os.sched_getscheduler(0))  # os.SCHED_OTHER 0, os.SCHED_BATCH 3
        msg.metric_names = list(metrics)
        msg.metric_values = [float(v) for v in metrics.values()]
        self.message = msg
        self._deadline = time.monotonic() + self.match_timeout
        self._drop_reasons = Counter(counts.drop_reasons)
        self.namespace = self.node.get_namespace()

    def try_send(self) -> bool:
        """Publish the prepared report once ``expected`` subscribers are matched (or the match timeout has
        passed); True once it has gone out."""
        if self.sent or self.message is None:
            return self.sent
        if self.publisher.get_subscription_count() < max(self.expected, 1) and time.monotonic() < self._deadline:
            return False  # a listener may still be discovering us
        self.publisher.publish(self.message)
        self.sent = True
        for reason, n in self._drop_reasons.items():
            topic, _, why = reason.partition(": ")
            self.node.get_logger().warning(f"dropped {n} message(s) on {self.node.resolve_topic_name(topic)}: {why}")
        return True

    def wait_acked(self, timeout: float = 1.0) -> None:
        """At the end of the process: wait (at most ``timeout`` s) until the listeners have the report."""
        if self.sent:
            self.publisher.wait_for_all_acked(rclpy.duration.Duration(nanoseconds=int(timeout * 1e9)))
