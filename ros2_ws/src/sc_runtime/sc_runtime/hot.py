"""The hot ports a component declares and the runtime drives: raw subscriptions taken by the runtime (never by
rclpy's executor), publishers of CDR bytes, and real-time timers at wall-clock deadlines (sc_runtime.component
creates them; sc_runtime.executor drives them).

The exchange inside a process is direct, as rclcpp's intra-process communication: a hot publisher hands its bytes
to the inbox of every hot subscription of its topic in the same process (no middleware publish, wake-up or take),
and publishes through the middleware only while a reader outside the process is matched (the recorder in its own
process, a probe, a viewer). A subscription takes its inbox first, then the middleware's samples, dropping those a
publisher of its own process wrote (it had them from the inbox): the same bytes either way, each once, in order.
A transient-local publisher keeps its history while it publishes to the inboxes only, and hands it to the middleware
when a reader outside the process matches, as the middleware's own history would have served that reader.

The time master's clock reaches the sim-time clocks of the nodes of its process the same way: rclpy's time source
of such a node no longer subscribes to the clock topic (the runtime hands it to the publisher,
:attr:`HotPublisher.clocks`), which sets its time at each publication, as the time source's own callback would."""

from __future__ import annotations

import struct
import time
from collections import deque
from collections.abc import Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy
from rclpy.time import Time
from rclpy.time_source import TimeSource

from sc_runtime.writer_filter import GidTaker, WriterFilter, publisher_gid

# How often held messages of a not yet attributed writer are looked up again [s] (each look-up
# reads the ROS graph: tens of microseconds).
ATTRIBUTION_RETRY = 0.001
_CLOCK_STAMP = struct.Struct("<iI")  # rosgraph_msgs/Clock after the encapsulation: sec, nanosec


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

    __slots__ = ("subscription", "callback", "writers", "batched", "urgent", "queued", "polled", "active", "inbox",
                 "local_gids", "_taker", "_handle", "_type", "_held", "_next_retry")

    def __init__(self, subscription, callback: Callable[[bytes], None], writers: WriterFilter | None = None,
                 batched: bool = False, urgent: bool = False) -> None:
        self.subscription = subscription
        self.batched = batched
        self.urgent = urgent  # taken first of the readers queued (sc_runtime.component.create_hot_subscription)
        self.queued = False  # in the runtime's queue of subscriptions to take
        self.polled = True  # the middleware's samples are taken too, not only the inbox (cleared by an inbox delivery)
        self.active = False  # set by the runtime: its node has started and not finished
        self.callback = callback
        self.writers = writers
        # The bytes hot publishers of this process handed over, in order, as many as the subscription's QoS history
        # keeps (all, for keep-all).
        qos = subscription.qos_profile
        self.inbox: deque[bytes] = deque(maxlen=None if qos.history == HistoryPolicy.KEEP_ALL else qos.depth)
        self.local_gids: frozenset[bytes] = frozenset()  # this process's hot writers on the topic (set by the runtime)
        self._taker = GidTaker(subscription) if writers is not None else None
        self._handle = subscription.handle
        self._type = subscription.msg_type
        self._held: deque[tuple[bytes, bytes, float]] = deque()  # (data, writer GID, monotonic time taken)
        self._next_retry = 0.0

    def watch_local_writers(self, gids: frozenset[bytes]) -> None:
        """The GIDs of this process's hot writers on the topic: their samples come by the inbox, and the copies the
        middleware also brings (while a reader outside the process is matched) are dropped (set by the runtime)."""
        self.local_gids = gids
        if gids and self._taker is None:
            self._taker = GidTaker(self.subscription)

    def take_all(self) -> int:
        """Hand every message already received to the callback, the inbox first, then (when :attr:`polled`: the
        runtime's sweep, a wake-up of the wait set) the middleware's; return how many were taken."""
        n = 0
        inbox = self.inbox
        if inbox:
            callback = self.callback
            while inbox:
                callback(inbox.popleft())
                n += 1
        if not self.polled:
            self.polled = True
            return n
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
            if taken[1] in self.local_gids:  # a copy of a sample of this process: the inbox had it
                continue
            n += 1
            if self.writers is None:
                self.callback(taken[0])
                continue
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
    """A publisher of CDR bytes: to the inboxes of its readers in this process, and through the middleware while a
    reader outside the process is matched (``remote``; see the module docstring). ``node`` is its node's
    (namespace, name), which a reader's writer filter checks once, when the runtime wires the two."""

    __slots__ = ("publisher", "topic_name", "expected", "node", "remote", "remote_count", "local", "rejecting",
                 "clocks", "history", "_publish", "_notify", "_gid")

    def __init__(self, publisher, expected: int = 0, node: tuple[str, str] = ("/", "")) -> None:
        self.publisher = publisher
        self.topic_name = publisher.topic_name
        self.expected = expected  # matched subscribers the node waits for before it starts
        self.node = node
        self.remote = True  # a reader outside the process may be matched: publish through the middleware too
        self.remote_count = 0  # publications that went through the middleware
        self.local: tuple[HotSubscription, ...] = ()  # this process's readers of the topic that accept this writer
        self.rejecting: tuple[HotSubscription, ...] = ()  # ... and those whose writer filter refuses it
        self.clocks: tuple[TimeSource, ...] = ()  # a clock topic's: the time sources of this process it sets
        # A transient-local writer's history while no reader outside the process is matched: what the middleware's
        # history would have kept for a reader that joins later (a viewer open across runs), handed to the
        # middleware when one does (set_remote), so that it gets the run from its first sample, as before.
        qos = publisher.qos_profile
        transient = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL and qos.history == HistoryPolicy.KEEP_LAST
        self.history: deque[bytes] | None = deque(maxlen=qos.depth) if transient else None
        self._publish = publisher.publish
        self._notify: Callable[[tuple[HotSubscription, ...]], None] | None = None
        self._gid: bytes | None = None

    def attach(self, notify: Callable[[tuple[HotSubscription, ...]], None]) -> None:
        """Called by the runtime: ``notify(readers)`` after every publication that filled their inboxes."""
        self._notify = notify

    @property
    def attached(self) -> bool:
        """Whether the runtime has wired it to this process's readers (:meth:`attach`)."""
        return self._notify is not None

    @property
    def gid(self) -> bytes:
        """The middleware's GID of this writer."""
        if self._gid is None:
            self._gid = publisher_gid(self.publisher)
        return self._gid

    def publish(self, data: bytes) -> None:
        """Publish serialised bytes."""
        if self.remote:
            self._publish(data)
            self.remote_count += 1
        elif self.history is not None:
            self.history.append(data)
        if self.clocks:
            self._set_clocks(data)
        local = self.local
        if local:
            for reader in local:
                reader.inbox.append(data)
            self._notify(local)
        for reader in self.rejecting:
            reader.writers.reject()

    def _set_clocks(self, data: bytes) -> None:
        """What each time source's clock_callback does with a /clock message (its last time, its clocks' ROS time
        override), from the bytes: one Time for all, no message built (two time sources: 6.5 -> 3.2 us a publication
        here, at 1 kHz)."""
        sec, nanosec = _CLOCK_STAMP.unpack_from(data, 4)
        now = Time(nanoseconds=sec * 1_000_000_000 + nanosec, clock_type=ClockType.ROS_TIME)
        for time_source in self.clocks:
            time_source._last_time_set = now
            for clock in time_source._associated_clocks:
                clock.set_ros_time_override(now)

    def set_remote(self, remote: bool) -> None:
        """Publish through the middleware from now on (a reader outside the process is matched), or no more. A
        transient-local writer first hands the middleware the history it kept meanwhile, oldest first."""
        if remote and not self.remote and self.history:
            for data in self.history:
                self._publish(data)
            self.remote_count += len(self.history)
            self.history.clear()
        self.remote = remote

    def get_subscription_count(self) -> int:
        """Matched subscriptions (of every process), the time sources it sets counted as theirs."""
        return self.publisher.get_subscription_count() + len(self.clocks)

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
