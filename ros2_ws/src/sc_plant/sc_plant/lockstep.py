"""The lock-step protocol between plant, FOC and position controller, in one place.

Step k, t_k = k Tc (integer nanoseconds, see ``timing``). Every wait is keyed on a stamp:

    plant       publish /drive/state(t_k) [position_tick], at position ticks /joint_states(t_k),
                at clock ticks /clock(t_k)
                WAIT /drive/pwm_command with stamp t_k          (from foc_node)
                hold the duties over [t_k, t_k+1), integrate, k += 1
    controller  on /joint_states(t_k): iq*(t_k) -> /drive/current_command(t_k), /controller/state(t_k)
    foc         on /drive/state(t_k): if position_tick WAIT /drive/current_command with stamp t_k
                (from position_controller_node); duties from the latest command -> /drive/pwm_command(t_k)

A message whose stamp is not the one waited for is dropped and counted. A wait longer than
its wall-clock timeout ends the node's run with :class:`LockstepTimeoutError`, naming the node
waited for and the stamp. Before the first step the plant waits until every subscriber it
needs is matched; each node waits for its own publisher to be matched before its first
publication, so no message of a run is lost. Real-time mode (lockstep false): nothing waits,
the plant steps on the wall clock and uses the latest command.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from builtin_interfaces.msg import Time
from rclpy.callback_groups import CallbackGroup
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sc_plant.timing import NS_PER_S
from sc_plant.writer_filter import GidTaker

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
TOPIC_DIAGNOSTICS = "/diagnostics"

TOPIC_DRIVE_STATE = "/drive/state"
TOPIC_PWM = "/drive/pwm_command"
TOPIC_JOINTS = "/joint_states"
TOPIC_CURRENT_COMMAND = "/drive/current_command"
TOPIC_CONTROLLER_STATE = "/controller/state"
TOPIC_CLOCK = "/clock"
TOPIC_RUN_REPORT = "/run_report"


class LockstepTimeoutError(RuntimeError):
    """A lock-step wait passed its wall-clock timeout."""


def to_stamp(stamp_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time."""
    return Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)


def from_stamp(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def all_finite(*values: float) -> bool:
    """True when every value is a finite number."""
    return all(math.isfinite(v) for v in values)


def spin_until(executor, done: Callable[[], bool], timeout: float, what: str,
               stop: Callable[[], bool] = lambda: False) -> bool:
    """Spin ``executor`` until ``done()``; False if ``stop()`` became true first.

    Raises LockstepTimeoutError with ``what`` when ``timeout`` wall-clock seconds pass.
    """
    deadline = time.monotonic() + timeout
    while not done():
        if stop():
            return False
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            raise LockstepTimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        executor.spin_once(timeout_sec=min(remaining, 0.05))
    return True


def wait_for_subscribers(publisher, count: int, timeout: float, stop: Callable[[], bool] = lambda: False) -> bool:
    """Block until ``publisher`` is matched by ``count`` subscriptions (DDS matches without spinning)."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        if stop():
            return False
        if time.monotonic() > deadline:
            raise LockstepTimeoutError(
                f"timed out after {timeout:g} s waiting for {count} subscriber(s) of {publisher.topic_name} "
                f"(have {publisher.get_subscription_count()})"
            )
        time.sleep(0.005)
    return True


# The longest single wait of a HotLoop [s]. The middleware's wait set now and then misses the wake-up of
# a sample that arrived just before the wait began (~1 in 1500 round trips here, each then costing the
# whole wait): a short slice bounds that cost, at ~200 idle wake-ups per second.
WAIT_SLICE = 0.005
# How often a HotLoop serves the node's other entities (parameters, services, /clock) [s of wall time]:
# each time costs three executor spins (~0.2 ms each here: the executor rebuilds its wait set of every
# entity); every 20 ms cost ~10 % of a pinned lock-step run's speed here (RTF 0.51 against 0.57 with no serving).
SERVICE_INTERVAL = 0.05


class HotCallbackGroup(CallbackGroup):
    """The group of a node's hot subscriptions: only :class:`HotLoop` takes them, the executor never does."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class HotLoop:
    """Wait for and take messages of a node's hot subscriptions without the executor.

    rclpy's executor rebuilds its wait set and walks every entity of the node at each
    spin_once (about 100 us here); the lock-step loop waits on one or two subscriptions
    thousands of times a second. This waits on just those and hands each message to the
    subscription's own callback, so the executor path and this path process a message the
    same way. The hot subscriptions belong to a :class:`HotCallbackGroup`, so the executor
    leaves them alone; everything else (parameter services, /clock) is served by ``service()``,
    which spins the executor without blocking, at most every ``SERVICE_INTERVAL`` of wall time
    (each spin rebuilds the executor's wait set: ~0.2 ms here).

    ``writer_filters`` maps a subscription to a WriterFilter: its messages are taken with the
    sending writer's GID, and one from a writer the filter does not accept is not given to the
    callback but counted as dropped by the filter.
    """

    def __init__(self, node, executor, subscriptions, writer_filters: dict | None = None) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        self._subscriptions = list(subscriptions)
        self._filtered = {sub: (GidTaker(sub), writers) for sub, writers in (writer_filters or {}).items()}
        self._executor = executor
        self._context_handle = node.context.handle
        self._wait_set = _rclpy.WaitSet(len(self._subscriptions), 0, 0, 0, 0, 0, self._context_handle)
        self._next_service = time.monotonic() + SERVICE_INTERVAL
        self._first_message_cpu: float | None = None

    def take_all(self) -> int:
        """Run the callback of every message already received; return how many."""
        n = 0
        for sub in self._subscriptions:
            filtered = self._filtered.get(sub)
            while filtered is not None:
                taken = filtered[0].take()
                if taken is None:
                    break
                if filtered[1].accepts(taken[1]):
                    sub.callback(taken[0])
                else:
                    filtered[1].reject()
                n += 1
            while filtered is None:
                with sub.handle:
                    info = sub.handle.take_message(sub.msg_type, sub.raw)
                if info is None:
                    break
                sub.callback(info[0])
                n += 1
        if n and self._first_message_cpu is None:
            self._first_message_cpu = time.process_time()
        return n

    def cpu_time(self) -> float:
        """CPU time [s] of this whole process (every thread: DDS's too) since the first message taken."""
        return 0.0 if self._first_message_cpu is None else time.process_time() - self._first_message_cpu

    def serve_if_due(self) -> None:
        """:meth:`service` when ``SERVICE_INTERVAL`` has passed since the last time (a loop that never waits,
        as the real-time plant running behind, calls this itself)."""
        now = time.monotonic()
        if now >= self._next_service:
            self._next_service = now + SERVICE_INTERVAL
            self.service()

    def wait(self, timeout: float) -> None:
        """Block until one of the subscriptions has data or ``timeout`` [s] passes."""
        self.serve_if_due()
        ws = self._wait_set
        ws.clear_entities()
        for sub in self._subscriptions:
            ws.add_subscription(sub.handle)
        ws.wait(int(timeout * 1e9))

    def service(self) -> None:
        """Serve parameter services, /clock and the rest (never the hot subscriptions), without blocking."""
        for _ in range(3):
            self._executor.spin_once(timeout_sec=0.0)

    def run_until(self, done: Callable[[], bool], timeout: float, what: str,
                  stop: Callable[[], bool] = lambda: False) -> bool:
        """Take messages until ``done()``; False if ``stop()`` first; LockstepTimeoutError after ``timeout``."""
        deadline = time.monotonic() + timeout
        while True:
            self.take_all()
            if done():
                return True
            if stop():
                return False
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise LockstepTimeoutError(f"timed out after {timeout:g} s waiting for {what}")
            self.wait(min(remaining, WAIT_SLICE))
