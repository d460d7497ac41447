"""A node the runtime drives: it declares its ports and reacts; it owns no loop.

A :class:`Component` is an rclpy Node that declares, besides its parameters, publishers and
services:
    hot publishers      publishers of CDR bytes (to their readers of the same process directly: sc_runtime.hot)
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
from collections.abc import Callable

from rclpy.node import Node

from sc_runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from sc_runtime.hot import HotCallbackGroup, HotPublisher, HotSubscription, PacedTimer
from sc_runtime.lockstep import Wait
from sc_runtime.qos import NO_PUBLISHER_EVENTS, NO_SUBSCRIPTION_EVENTS
from sc_runtime.reports import Counts, RunReporter
from sc_runtime.writer_filter import WriterFilter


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
        # since the first message [s]: the process's CPU time, its loop thread's and how long the loop polled toward
        # real-time deadlines (set by the runtime at the first message: sc_runtime.executor.HotExecutor._loop_figures)
        self.loop_figures: Callable[[], dict[str, float]] | None = None
        self.refused_requests = 0  # service requests that raised, answered as failures (sc_runtime.guards)

    # -- ports -----------------------------------------------------------------------------------
    def create_hot_subscription(self, msg_type, topic: str, callback: Callable[[bytes], None], qos,
                                writers: WriterFilter | None = None, batched: bool = False,
                                urgent: bool = False) -> HotSubscription:
        """A raw subscription that the runtime takes and hands to ``callback(bytes)``; ``batched``: taken every
        few milliseconds rather than at every round (a reader that only needs everything, in order); ``urgent``:
        taken first of the readers a publication in this process reached (a sample whose answer is due within the
        current-loop period: the FOC's)."""
        subscription = self.create_subscription(msg_type, topic, callback, qos, raw=True,
                                                callback_group=self.hot_group, event_callbacks=NO_SUBSCRIPTION_EVENTS)
        hot = HotSubscription(subscription, callback, writers, batched, urgent)
        self.hot_subscriptions.append(hot)
        if self.ports_hook is not None:
            self.ports_hook(self)
        return hot

    def create_hot_publisher(self, msg_type, topic: str, qos, expected_subscribers: int = 0) -> HotPublisher:
        """A publisher of CDR bytes whose readers in this process get them directly; the node does not start
        before ``expected_subscribers`` are matched (:meth:`unmatched`: nothing it sends is lost)."""
        hot = HotPublisher(self.create_publisher(msg_type, topic, qos, event_callbacks=NO_PUBLISHER_EVENTS),
                           expected_subscribers,
                           (self.get_namespace(), self.get_name()))
        self.hot_publishers.append(hot)
        if self.ports_hook is not None:
            self.ports_hook(self)
        return hot

    def wired_publishers(self) -> list[HotPublisher]:
        """Every hot publisher the runtime wires to this process's readers: the hot ports' and /diagnostics' (which
        stays through a lifecycle cleanup)."""
        return [*self.hot_publishers, self.diagnostics.publisher]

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
        loop = self.loop_figures() if self.loop_figures is not None else {}
        cpu = loop.pop("cpu_time", None)  # the rest, loop_cpu_time and polling_time [s], are parts of it
        metrics = {**self.metrics(), "pid": float(os.getpid()),
                   # of the hot publications, those that went through the middleware (a reader outside the process)
                   "middleware_publications": float(sum(p.remote_count for p in self.hot_publishers)), **loop}
        self.reporter.prepare(self.counts, status, metrics, self.report_stamp(), self.fault_lines(), cpu)
        if self.finished_hook is not None:
            self.finished_hook(self)

    @property
    def finished(self) -> bool:
        """True once :meth:`finish` was called."""
        return self.status is not None
