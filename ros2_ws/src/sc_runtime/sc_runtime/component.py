"""A node the runtime drives: it declares its ports and reacts; it owns no loop.

A :class:`Component` is an rclpy Node that declares, besides its parameters, publishers and
services:
    hot publishers      publishers of CDR bytes (the runtime takes their readers of the same process at once)
    hot subscriptions   raw subscriptions the runtime takes (never rclpy's executor), each
                        message handed to the node's callback, optionally only from the writers
                        of an expected node (:class:`~sc_runtime.writer_filter.WriterFilter`)
    waits               lock-step waits with a wall-clock timeout (:class:`~sc_runtime.lockstep.Wait`)
    paced timers        real-time callbacks at wall-clock deadlines (:class:`PacedTimer`)
and answers :meth:`not_ready` (what it still waits for before its hot topics are taken: matched
subscribers, say), :meth:`on_start`, :meth:`on_stop` and :meth:`metrics`. When its run is over it
calls :meth:`finish` with "ok" or the error; the runtime then sends its report.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable

from rclpy.callback_groups import CallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node

from sc_runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from sc_runtime.lockstep import Wait
from sc_runtime.reports import Counts, RunReporter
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


class Component(Node):
    """An rclpy node driven by :class:`~sc_runtime.executor.HotExecutor` (see the module docstring).

    ``start_timeout`` [s]: how long :meth:`not_ready` may keep the node from starting before its
    run fails with what it waited for (0: as long as it takes, so that nodes started by hand come up in
    any order and at any pace).
    """

    def __init__(self, node_name: str, **kwargs) -> None:
        # rclpy's sim-time clock subscribes to /clock; the time master publishes its namespace's "clock": in a
        # namespace (-r __ns:=/axis1) the node follows /axis1/clock, at the root /clock as usual.
        kwargs.setdefault("cli_args", ["--ros-args", "-r", "/clock:=clock"])
        super().__init__(node_name, **kwargs)
        self.counts = Counts()
        self.hot_subscriptions: list[HotSubscription] = []
        self.hot_publishers: list[HotPublisher] = []
        self.waits: list[Wait] = []
        self.paced_timers: list[PacedTimer] = []
        self.status: str | None = None  # None while running, then "ok" or the error that ended the run
        self.start_timeout = 0.0
        self.hot_group = HotCallbackGroup()
        self.reporter = RunReporter(self)
        self.diagnostics = Diagnostics(self)
        self.started = False  # set by the runtime when the node is ready and has started
        self.finished_hook: Callable[[Component], None] | None = None  # set by the runtime
        self.ports_hook: Callable[[Component], None] | None = None  # set by the runtime: the hot ports changed
        self.cpu_at_first_message: float | None = None  # process CPU time [s], set by the runtime
        self.refused_requests = 0  # service requests that raised, answered as failures (sc_runtime.guards)

    # -- ports -----------------------------------------------------------------------------------
    def create_hot_subscription(self, msg_type, topic: str, callback: Callable[[bytes], None], qos,
                                writers: WriterFilter | None = None, batched: bool = False) -> HotSubscription:
        """A raw subscription that the runtime takes and hands to ``callback(bytes)``; ``batched``: taken every
        few milliseconds rather than at every round (a reader that only needs everything, in order)."""
        subscription = self.create_subscription(msg_type, topic, callback, qos, raw=True,
                                                callback_group=self.hot_group)
        hot = HotSubscription(subscription, callback, writers, batched)
        self.hot_subscriptions.append(hot)
        if self.ports_hook is not None:
            self.ports_hook(self)
        return hot

    def create_hot_publisher(self, msg_type, topic: str, qos, expected_subscribers: int = 0) -> HotPublisher:
        """A publisher of CDR bytes whose readers in this process the runtime takes at once; the node does not start
        before ``expected_subscribers`` are matched (:meth:`unmatched`: nothing it sends is lost)."""
        hot = HotPublisher(self.create_publisher(msg_type, topic, qos), expected_subscribers)
        self.hot_publishers.append(hot)
        if self.ports_hook is not None:
            self.ports_hook(self)
        return hot

    def release_ports(self) -> None:
        """Destroy every hot publisher and subscription (a lifecycle cleanup: the node's DDS resources go; its
        readers lose the writers, its writers' history goes with them). The runtime stops taking them."""
        for hot in self.hot_subscriptions:
            hot.close()
            self.destroy_subscription(hot.subscription)
        for pub in self.hot_publishers:
            self.destroy_publisher(pub.publisher)
        self.hot_subscriptions.clear()
        self.hot_publishers.clear()
        if self.ports_hook is not None:
            self.ports_hook(self)

    def create_wait(self, timeout: float, describe: Callable[[], str]) -> Wait:
        """A lock-step wait whose timeout [s] ends the run with ``describe()`` (see Wait)."""
        wait = Wait(timeout, describe)
        self.waits.append(wait)
        return wait

    def create_paced_timer(self, period: float, callback: Callable[[int, float], bool]) -> PacedTimer:
        """A real-time timer of period [s] (see PacedTimer); started by the node (``timer.start``)."""
        timer = PacedTimer(period, callback)
        self.paced_timers.append(timer)
        return timer

    # -- reactions (overridden by the nodes) -------------------------------------------------------
    def not_ready(self) -> str | None:
        """What the node still waits for before its hot topics are taken (None: ready): by default the
        subscribers its hot publishers expect."""
        return self.unmatched()

    def unmatched(self) -> str | None:
        """The first hot publisher with fewer matched subscribers than it expects, said, or None."""
        for pub in self.hot_publishers:
            have = pub.get_subscription_count()
            if have < pub.expected:
                return f"{pub.expected} subscriber(s) of {pub.topic_name} (have {have})"
        return None

    def on_start(self) -> None:
        """Called once, when the node is ready."""

    def on_stop(self) -> None:
        """A stop was asked for (SIGINT/SIGTERM): the run ends well."""
        self.finish("ok")

    def on_timeout(self, wait: Wait) -> None:
        """A lock-step wait timed out: the run ends with the error."""
        error = f"{self.get_name()}: {wait.error()}"
        self.get_logger().error(error)
        self.finish(error)

    def metrics(self) -> dict[str, float]:
        """End-of-run figures for the report (SI units)."""
        return {}

    def report_stamp(self):
        """The report's header stamp (builtin_interfaces/Time) or None."""
        return None

    def fault_lines(self) -> list[str]:
        """Every trip of the run, for the report."""
        return []

    def run_state(self) -> str:
        """waiting to start, running or finished."""
        return "finished" if self.finished else "running" if self.started else "waiting to start"

    def diagnostic_state(self) -> tuple[bytes, str]:
        """(level, message) of the node's /diagnostics status (nodes with a fault add it)."""
        if self.finished:
            return (OK, "finished") if self.status == "ok" else (ERROR, self.status)
        if not self.started:
            return WARN, f"waiting for {self.not_ready() or 'the start'}"
        return OK, "running"

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        """The node's own key-values for /diagnostics; ``elapsed`` [s] since the last publication."""
        return {}

    # -- the end of the run ------------------------------------------------------------------------
    def finish(self, status: str) -> None:
        """The node's run is over ("ok" or the error): its hot topics are no longer taken, its report goes out."""
        if self.status is not None:
            return
        self.status = status
        cpu = None if self.cpu_at_first_message is None else time.process_time() - self.cpu_at_first_message
        metrics = {**self.metrics(), "pid": float(os.getpid())}
        self.reporter.prepare(self.counts, status, metrics, self.report_stamp(), self.fault_lines(), cpu)
        if self.finished_hook is not None:
            self.finished_hook(self)

    @property
    def finished(self) -> bool:
        """True once :meth:`finish` was called."""
        return self.status is not None
