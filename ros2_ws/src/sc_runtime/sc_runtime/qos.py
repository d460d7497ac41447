"""The QoS of the system's topics, in lock-step and in real time."""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Hot topics in lock-step: reliable, deep enough that a slow reader (the recorder) never loses a
# sample, and transient-local: a publisher sees a subscription as matched before that subscription
# has matched the publisher, and a volatile reader drops what was sent in between. Transient-local
# readers get those samples from the writer's history instead, so the first step is never lost.
LOCKSTEP_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=5000,  # 1 s of /drive/state: how far the recorder may lag before a sample is overwritten
)
# Real-time mode: only the newest sample matters; a reader that falls behind skips stale ones.
# Best effort, as sensor data: a reliable reader delivers in order, so one lost sample would hold
# every newer one back until the writer's next heartbeat repairs it (stalls of 50-100 ms seen here).
REALTIME_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
)


# The recorder in real-time mode: best effort too (it matches both kinds of writer), deep enough
# to take bursts.
REALTIME_RECORDER_QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
)


def loop_qos(lockstep: bool) -> QoSProfile:
    """QoS of the hot topics in the given mode."""
    return LOCKSTEP_QOS if lockstep else REALTIME_QOS


# End-of-run reports: kept for late joiners.
REPORT_QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)

# Fault reports: kept for late joiners (the recorder, a monitor started later).
DIAGNOSTICS_QOS = REPORT_QOS

# The system's own publishers and subscriptions have no handlers of the middleware's QoS events (rclpy's default: a
# warning of an incompatible QoS). Each handler is a waitable that rclpy's executor adds to every wait set it builds:
# 12-14 per node, ~0.4 ms of each serving of a node here, two real-time periods. A reader with an incompatible QoS is
# warned on its own side.
NO_PUBLISHER_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
NO_SUBSCRIPTION_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)
