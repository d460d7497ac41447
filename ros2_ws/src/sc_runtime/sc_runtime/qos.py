"""The QoS of the system's topics, in lock-step and in real time."""

from __future__ import annotations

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
