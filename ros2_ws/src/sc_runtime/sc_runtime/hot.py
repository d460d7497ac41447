"""The hot ports a component declares and the runtime drives: raw subscriptions taken by the runtime (never by
rclpy's executor), publishers of CDR bytes that tell the runtime their readers in the process have a sample, and
real-time timers at wall-clock deadlines (sc_runtime.component creates them; sc_runtime.executor drives them)."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.duration import Duration

from sc_runtime.writer_filter import GidTaker, WriterFilter

# How often held messages of a not yet attributed writer are looked up again [s] (each look-up
# reads the ROS graph: tens of microseconds).
ATTRIBUTION_RETRY = 0.001


class HotCallbackGroup(CallbackGroup):
    """The group of a node's hot subscriptions: only the runtime takes them, rclpy's executor never does."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class HotSubscription:
    """A raw subscription the runtime takes and hands, message by message, to ``callback(bytes)``.

    With ``writers`` (a WriterFilter) each message is taken with its writer's GID: one from another
    node's writer is dropped and counted, as is one sent before the node was created (an earlier run's,
    WriterFilter.not_before); one from a writer the graph has not attributed yet is held, in order, and looked
    up again until the filter's attribution timeout.
    """

    __slots__ = ("subscription", "callback", "writers", "batched", "queued", "_taker", "_handle", "_type",
                 "_held", "_next_retry")

    def __init__(self, subscription, callback: Callable[[bytes], None], writers: WriterFilter | None = None,
                 batched: bool = False) -> None:
        self.subscription = subscription
        self.batched = batched
        self.queued = False  # in the runtime's queue of subscriptions to take
        self.callback = callback
        self.writers = writers
        self._taker = GidTaker(subscription) if writers is not None else None
        self._handle = subscription.handle
        self._type = subscription.msg_type
        self._held: deque[tuple[bytes, bytes, float]] = deque()  # (data, writer GID, monotonic time taken)
        self._next_retry = 0.0

    def take_all(self) -> int:
        """Hand every message already received to the callback; return how many were taken."""
        n = 0
        if self._taker is None:
            handle, msg_type, callback = self._handle, self._type, self.callback
            while True:
                with handle:
                    info = handle.take_message(msg_type, True)
                if info is None:
                    return n
                callback(info[0])
                n += 1
        if self._held:
            self._release_held()
        while True:
            taken = self._taker.take()
            if taken is None:
                return n
            n += 1
            if taken[2] < self.writers.not_before:  # sent before the node started: an earlier run's
                self.writers.drop_stale()
                continue
            if self._held:  # behind a held message: keep the order
                self._held.append((taken[0], taken[1], time.monotonic()))
                continue
            verdict = self.writers.accepts(taken[1])
            if verdict:
                self.callback(taken[0])
            elif verdict is None:
                self._held.append((taken[0], taken[1], time.monotonic()))
                self._next_retry = time.monotonic() + ATTRIBUTION_RETRY
            else:
                self.writers.reject()

    def _release_held(self) -> None:
        now = time.monotonic()
        if now < self._next_retry:
            return
        self._next_retry = now + ATTRIBUTION_RETRY
        while self._held:
            data, gid, since = self._held[0]
            verdict = self.writers.accepts(gid)
            if verdict is None and now - since < self.writers.attribution_timeout:
                return  # still unknown: look again later
            self._held.popleft()
            if verdict:
                self.callback(data)
            else:
                self.writers.reject()

    def close(self) -> None:
        """Free the take buffer."""
        if self._taker is not None:
            self._taker.close()


class HotPublisher:
    """A publisher of CDR bytes that tells the runtime its readers in this process now have the sample."""

    __slots__ = ("publisher", "topic_name", "expected", "_publish", "_notify")

    def __init__(self, publisher, expected: int = 0) -> None:
        self.publisher = publisher
        self.topic_name = publisher.topic_name
        self.expected = expected  # matched subscribers the node waits for before it starts
        self._publish = publisher.publish
        self._notify: Callable[[str], None] | None = None

    def attach(self, notify: Callable[[str], None]) -> None:
        """Called by the runtime: ``notify(topic)`` after every publication."""
        self._notify = notify

    def publish(self, data: bytes) -> None:
        """Publish serialised bytes."""
        self._publish(data)
        if self._notify is not None:
            self._notify(self.topic_name)

    def get_subscription_count(self) -> int:
        """Matched subscriptions (of every process)."""
        return self.publisher.get_subscription_count()

    def wait_acked(self, timeout: float) -> bool:
        """Block (``timeout`` [s] at most) until every reliable reader has acknowledged every sample."""
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))


class PacedTimer:
    """A real-time callback at wall-clock deadlines ``origin + n period`` (n = 1, 2, ...), driven by the runtime.

    ``callback(n, lateness [s])`` returns True when it has done step n (the timer moves on to n + 1)
    or False to be called again shortly (it waits for something first). After a stall the runtime
    calls it back to back until it has caught up; the callback decides what a late step does.
    """

    __slots__ = ("period", "callback", "origin", "n")

    def __init__(self, period: float, callback: Callable[[int, float], bool]) -> None:
        self.period = period  # [s]
        self.callback = callback
        self.origin: float | None = None  # monotonic time of step 0, once started
        self.n = 1

    def start(self, origin: float) -> None:
        """Step 0 happened at monotonic time ``origin``; the first call is due one period later."""
        self.origin, self.n = origin, 1

    def stop(self) -> None:
        """No more calls until the next :meth:`start`."""
        self.origin = None

    @property
    def due(self) -> float:
        """Monotonic time step n is due (inf before the start)."""
        return float("inf") if self.origin is None else self.origin + self.n * self.period

    def fire(self, now: float) -> bool:
        """Call back for step n if it is due at ``now``; True when the step was done."""
        due = self.due
        if now < due or not self.callback(self.n, now - due):
            return False
        self.n += 1
        return True
