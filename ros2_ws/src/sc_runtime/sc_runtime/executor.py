"""The runtime that drives every component of a process, in every deployment.

One loop, in this order, until every component has finished and reported (or a stop):

    take       the hot subscriptions that may have data, each message handed to its node's
               callback: those a hot publisher of this process has just handed bytes to (their
               inboxes: the exchange inside a process is direct, sc_runtime.hot; the urgent ones
               first, the FOC's samples; a callback's answers right after it, what those answer
               in the next round, no wait), those the wait set reported ready, and
               all of them every SWEEP_INTERVAL (samples from other processes, in a busy loop);
               batched subscriptions (a recorder's) every BATCH_INTERVAL
    pace       real time: call each paced timer whose wall-clock deadline has come
    serve      every SERVICE_INTERVAL of wall time: the start gates of components not started yet, overdue
               lock-step waits, pending reports, and which hot publishers have a reader outside the
               process (only those publish through the middleware); and, one component at a time, in
               turn (each every SERVICE_INTERVAL), its /diagnostics (every second), its services' requests
               (parameters, lifecycle, ~/reset_fault: sc_runtime.services) and rclpy's executor for what
               else is not hot (an action server, /clock for use_sim_time from another process).
               Real time: only in the slack after a period's exchange, not just before a deadline
    wait       nothing taken: check the lock-step waits, then block on one wait set of every
               hot subscription but the batched until a message arrives, the next deadline, or WAIT_SLICE

rclpy's executor rebuilds its wait set of every entity of every node at each spin (~0.2 ms
per node here), so the hot path never goes through it; the hot subscriptions belong to a
callback group it never executes (:class:`~sc_runtime.component.HotCallbackGroup`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.time_source import TimeSource
from rosgraph_msgs.msg import Clock

from sc_runtime.component import Component
from sc_runtime.guards import guard_services
from sc_runtime.hot import HotSubscription
from sc_runtime.services import ExecutorWork, answer_requests, needs_executor, take_services

# The longest single wait [s]. The middleware's wait set now and then misses the wake-up of a sample
# that arrived just before the wait began (~1 in 1500 round trips here, each then costing the whole
# wait): a short slice bounds that cost, at ~200 idle wake-ups per second.
WAIT_SLICE = 0.005
# How often the runtime serves everything that is not hot [s of wall time], each component in turn: serving every
# 20 ms cost ~10 % of a pinned lock-step run's speed (RTF 0.51 against 0.57 with no serving). One serving holds the
# loop for one component (its services' takes, sc_runtime.services, ~0.1-0.15 ms here; the controller's action server
# through rclpy's executor ~0.4 ms), not for every one at once (~1 ms for the composed four through rclpy's executor:
# 4-5 periods of a real-time run late at each).
SERVICE_INTERVAL = 0.05
# The most callbacks of rclpy's executor (an action server's request, a subscription's message, ...) one serving of a
# component runs; it stops at the first wait that finds none ready (one wait-set build when there is nothing to do).
SERVE_CALLBACKS = 8
# How often every hot subscription is taken while the loop is busy [s]: samples from other processes
# are not announced by a publisher of ours (a take that finds nothing costs ~2-6 us here).
SWEEP_INTERVAL = 0.001
# The same in a real-time process (one with paced timers, the drive's): a command from another process waits for
# the next sweep while the loop polls towards its deadlines, so the sweep bounds the controller link's latency
# (every 1 ms: p50 595-631 us in a real-time drive run here; every 0.2 ms: 301-323 us, no more late periods).
REALTIME_SWEEP_INTERVAL = 0.0002
# How often batched subscriptions are taken [s of wall time]: while the hot ones keep the loop busy, and in a
# process with batched subscriptions only (a recorder of its own), where a wake-up per sample would cost more
# than the takes (the hot topics keep 1 s of samples for a reader that lags).
BATCH_INTERVAL = 0.002
BATCH_OVERDUE = 0.02  # [s] past BATCH_INTERVAL after which a real-time loop takes its batch whatever its slack
# [s] past SERVICE_INTERVAL after which a real-time loop serves whatever its slack: one behind its deadlines has none,
# and its services (a ~/reset_fault, a parameter) went unanswered (one process per node in real time, 15-50 % of its
# periods late here: a reset unanswered in five calls of 2 s).
SERVICE_OVERDUE = 0.1
# How long a component may wait for its peers before it says what it waits for, and how often it says it again [s]
# (its start_timeout, 0 by default when started by hand, may be no limit).
START_PATIENCE = 10.0
# How long a process waits at its end, at most, for its readers to acknowledge what it published, all
# publishers together [s]. Only then may it exit: a reliable sample still in flight to a reader of another
# process (the recorder, say) is lost with the writer. Readers in the same process acknowledge at once;
# another process's do at the writer's next heartbeat (about a second here).
ACK_TIMEOUT = 5.0
# Real time: how long before a deadline the runtime stops blocking and polls instead [s]. A wait set's timed wake-up
# comes ~15 us after its timeout here (the process's timer slack at 1 ns: sc_runtime.process.precise_timers), but a
# process that sleeps closer to its deadline is woken later now and then on a shared machine: with 50 us instead of
# 150, 10 s real-time composed runs had 355-646 periods late against 328-557 (the CPU per period 134-145 us against
# 200, side by side), so the loop keeps polling for most of a 5 kHz period.
SPIN_MARGIN = 0.00015
# Real time: what is not hot (services, rclpy's executor, a recorder's batch) is done only this long before the next
# deadline at the latest [s] (a serving takes ~0.1-0.25 ms here, most of the slack after a period's exchange).
SERVE_MARGIN = 0.00015


class HotExecutor:
    """Drives ``components`` (rclpy nodes of one context) until all have finished and reported."""

    def __init__(self, components: Sequence[Component], context=None) -> None:
        self.components = list(components)
        self.executors = []  # rclpy's, one per component: served in turn (SERVICE_INTERVAL)
        self.executor_work: list[ExecutorWork] = []  # whether each has something to run
        for component in self.components:
            guard_services(component)  # a request the node did not expect is refused, never fatal
            take_services(component)  # answered by the runtime (sc_runtime.services), not rclpy's executor
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(component)
            self.executors.append(executor)
            self.executor_work.append(ExecutorWork(component, executor))
            component.finished_hook = self._on_finished
            component.ports_hook = self._on_ports_changed
        self._context = self.components[0].context if self.components else context
        self._not_started = list(self.components)
        self._created = time.monotonic()
        self._hot: list[HotSubscription] = []  # of the started components, taken in this order
        self._batched: list[HotSubscription] = []
        self._local_readers: dict[str, int] = {}  # topic -> hot subscriptions of this process (middleware readers)
        self._clock_sources: dict[TimeSource, str] = {}  # sim-time sources handed to a clock publisher here -> topic
        self._queue: list[HotSubscription] = []  # may have data: taken in the next round
        self._waits = []
        self._timers = []
        self._wait_set = None
        self._wait_entities: list[HotSubscription] = []
        self._serve_now = True
        self._turn = 0  # the index of the component served next
        self._cpu_at_first_message: float | None = None
        # [s of wall time] the loop spent polling toward real-time deadlines (rounds that only looked, SPIN_MARGIN
        # before each): CPU that waits, reported beside the process's CPU (Component.loop_figures)
        self.polling_time = 0.0
        self._polling_at_first_message = self._loop_cpu_at_first_message = 0.0
        self._wire()

    # -- the loop ----------------------------------------------------------------------------------
    def spin(self, stop: Callable[[], bool]) -> None:
        """Run until every component has finished and its report is out; ``stop()`` asks them to stop."""
        stopping = polling = False
        next_service = next_turn = next_batch = next_sweep = polled_at = 0.0
        take_queued, take_batched, timers = self._take_queued, self._take_batched, self._timers
        turns = SERVICE_INTERVAL / max(len(self.executors), 1)
        while True:
            if not stopping and stop():
                stopping = True
                for component in self.components:
                    if not component.finished:
                        component.on_stop()
            now = time.monotonic()
            if polling:  # the last round did nothing but look: its time was spent polling toward a deadline
                self.polling_time += now - polled_at
            polling = served = False
            if self._serve_now or self._may_serve(now, next_service):
                every, self._serve_now = self._serve_now, False
                next_service = now + SERVICE_INTERVAL
                if every:
                    next_turn = now + turns
                if self._serve(now, every):
                    return
                served = True
            elif self._may_serve(now, next_turn):
                next_turn = now + turns
                self._serve_component(self._turn)
                self._turn = (self._turn + 1) % len(self.executors)
                served = True
            if now >= next_sweep:
                next_sweep = now + (REALTIME_SWEEP_INTERVAL if timers else SWEEP_INTERVAL)
                self._queue_all()
            taken = take_queued()
            # (real time: in the slack after a period's exchange, unless a loop behind its deadlines found none for
            # BATCH_OVERDUE: a real-time reader keeps 0.2 s of /drive/state, sc_runtime.qos.REALTIME_RECORDER_QOS)
            if now >= next_batch and (self._slack(now) or now >= next_batch + BATCH_OVERDUE):
                next_batch = now + BATCH_INTERVAL
                taken += take_batched()
            if timers and not self._queue and self._fire_timers():  # (after what the last step set off)
                continue
            # (batched subscriptions not taken here: each look is a middleware take per topic, ~50 us for a
            # recorder's twelve)
            if not taken and not self._queue:
                polling = self._idle() and not served
                polled_at = now

    def deliver(self, readers: Sequence[HotSubscription]) -> None:
        """A hot publisher of this process has put a sample in the inboxes of ``readers``: take them next round."""
        queue = self._queue
        for hot in readers:
            if hot.active and not hot.queued and not hot.batched:
                hot.queued = True
                hot.polled = False  # the inbox only (unless the sweep or the wait set queues it as well)
                if hot.urgent:  # (the FOC's samples before the controller's, which the plant publishes first)
                    queue.insert(0, hot)
                else:
                    queue.append(hot)

    def _queue_all(self) -> None:
        for hot in self._hot:
            hot.polled = True
            if not hot.queued:
                hot.queued = True
                self._queue.append(hot)

    def _take_queued(self) -> int:
        """Take the subscriptions queued so far, each followed at once by those its callbacks queued (the answer to a
        sample before the next reader of the round: in real time the FOC's command reached the plant after the
        controller's law at every position tick, 60-120 us, the p99 of the command latency); what those queue is taken
        in the next round."""
        queue, self._queue = self._queue, []
        n = 0
        for hot in queue:
            hot.queued = False
            n += hot.take_all()
            if self._queue:
                answers, self._queue = self._queue, []
                for answer in answers:
                    answer.queued = False
                    n += answer.take_all()
        if n and self._cpu_at_first_message is None:
            self._first_message()
        return n

    def _take_batched(self) -> int:
        n = 0
        for hot in self._batched:
            n += hot.take_all()
        if n and self._cpu_at_first_message is None:
            self._first_message()
        return n

    def _fire_timers(self) -> bool:
        now = time.monotonic()
        fired = False
        for timer in self._timers:
            fired |= timer.fire(now)
        return fired

    def _idle(self) -> bool:
        """Nothing to take: fail overdue waits, then block until a message, the next deadline or WAIT_SLICE; True
        when it did not block (real time, the deadline within SPIN_MARGIN: the loop polls)."""
        now = time.monotonic()
        for wait in self._waits:
            if wait.overdue(now):
                self._timed_out(wait)
        if not self._hot and self._batched:  # a recorder alone: take in batches, not at every sample's wake-up
            time.sleep(BATCH_INTERVAL)
            return False
        timeout = WAIT_SLICE
        if self._timers:
            timeout = min(timeout, min(t.due for t in self._timers) - SPIN_MARGIN - now)
            if timeout <= 0.0:
                return True  # the deadline is close: poll
        wait_set = self._wait_set
        if wait_set is None:
            time.sleep(timeout)
            return False
        wait_set.clear_entities()
        for hot in self._wait_entities:
            wait_set.add_subscription(hot.subscription.handle)
        wait_set.wait(int(timeout * 1e9))
        for index, hot in enumerate(self._wait_entities):
            if wait_set.is_ready("subscription", index):
                hot.polled = True
                if not hot.queued:
                    hot.queued = True
                    self._queue.append(hot)
        return False

    # -- serving -----------------------------------------------------------------------------------
    def _slack(self, now: float) -> bool:
        """Time to serve: always in lock-step; in real time only between a period's exchange and the approach of the
        next deadline."""
        timers = self._timers
        return not timers or (not self._queue and min(t.due for t in timers) - now > SERVE_MARGIN)

    def _may_serve(self, now: float, due: float) -> bool:
        """A serving ``due`` [s, monotonic] may run now: in the slack, or SERVICE_OVERDUE after it came due."""
        return now >= due and (self._slack(now) or now >= due + SERVICE_OVERDUE)

    def _serve(self, now: float, every: bool) -> bool:
        """Everything that is not hot (with ``every``, every component's rclpy callbacks too: at a start, an end, a
        change of ports); True when every component has finished and reported."""
        if every:
            for index in range(len(self.components)):
                self._serve_component(index, every=True)
        for component in list(self._not_started):
            if component.finished:
                self._not_started.remove(component)
                continue
            waiting_for = component.not_ready()
            if waiting_for is None:
                self._start(component)
            elif 0.0 < component.start_timeout < now - self._created:
                self._not_started.remove(component)
                error = (f"{component.get_name()}: timed out after {component.start_timeout:g} s waiting for "
                         f"{waiting_for}")
                component.get_logger().error(error)
                component.finish(error)
            elif now - self._created > START_PATIENCE:  # (said every START_PATIENCE while it waits)
                component.get_logger().info(f"waiting for {waiting_for}", throttle_duration_sec=START_PATIENCE)
        for wait in self._waits:
            if wait.overdue(now):
                self._timed_out(wait)
        self._refresh_remote()
        done = True
        for component in self.components:
            done &= component.finished and component.reporter.try_send()
        return done

    def _serve_component(self, index: int, every: bool = False) -> None:
        """Component ``index``'s /diagnostics when due, its requests to its services (sc_runtime.services), and its
        rclpy executor's callbacks if it has other work for it (an action server, say) and some is ready (``every``: in
        any case). Real time: a turn that published /diagnostics (~0.1-0.2 ms here) leaves the rest to the next turn
        (the services' takes cost as much: both together, 0.3-0.5 ms, held the loop for two periods and more)."""
        component = self.components[index]
        if component.diagnostics.publish_if_due(time.monotonic()) and self._timers and not every:
            return
        answer_requests(component)
        if needs_executor(component) and (every or self.executor_work[index].pending()):
            self._serve_callbacks(self.executors[index])

    @staticmethod
    def _serve_callbacks(executor: SingleThreadedExecutor) -> None:
        """The callbacks of a component's rclpy executor ready now, SERVE_CALLBACKS at most (its spin_once, without a
        wait-set build for each call that finds nothing)."""
        for _ in range(SERVE_CALLBACKS):
            try:
                handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0.0)
            except (TimeoutException, ShutdownException, ExternalShutdownException):
                return
            handler()
            if handler.exception() is not None:
                raise handler.exception()

    def _start(self, component: Component) -> None:
        self._not_started.remove(component)
        self._hot.extend(h for h in component.hot_subscriptions if not h.batched)
        self._batched.extend(h for h in component.hot_subscriptions if h.batched)
        self._waits.extend(component.waits)
        self._timers.extend(component.paced_timers)
        component.started = True
        self._rebuild()
        component.on_start()
        component.diagnostics.publish()

    def _on_finished(self, component: Component) -> None:
        """A component's run is over: stop taking its topics, send its report soon."""
        mine = component.hot_subscriptions
        self._hot = [h for h in self._hot if h not in mine]
        self._batched = [h for h in self._batched if h not in mine]
        self._queue = [h for h in self._queue if h not in mine]
        self._waits = [w for w in self._waits if w not in component.waits]
        self._timers[:] = [t for t in self._timers if t not in component.paced_timers]
        self._rebuild()
        self._serve_now = True
        component.diagnostics.publish()

    def _on_ports_changed(self, component: Component) -> None:
        """A component created or released hot ports (its lifecycle's configure or cleanup): the process's writers
        and readers are wired again, and a started component's subscriptions are taken (those released, no more)."""
        if not component.started or component.finished:
            self._wire()
            return
        mine = component.hot_subscriptions
        others = [h for c in self.components if c is not component for h in c.hot_subscriptions]
        self._hot = [h for h in self._hot if h in others] + [h for h in mine if not h.batched]
        self._batched = [h for h in self._batched if h in others] + [h for h in mine if h.batched]
        self._queue = [h for h in self._queue if h in self._hot or h in self._batched]
        self._rebuild()

    def _timed_out(self, wait) -> None:
        owner = next(c for c in self.components if wait in c.waits)
        wait.disarm()
        owner.on_timeout(wait)

    def _rebuild(self) -> None:
        """The wiring of the process's writers and readers and the wait set of them all, after a start or an end."""
        self._wire()
        self._wait_entities = list(self._hot)  # (not the batched: taken every BATCH_INTERVAL, never woken for)
        count = len(self._wait_entities)
        self._wait_set = _rclpy.WaitSet(count, 0, 0, 0, 0, 0, self._context.handle) if count else None

    def _wire(self) -> None:
        """Wire every hot publisher of the process to the hot subscriptions of its topic here (their inboxes: those
        of the components not finished, started or not yet, as the middleware's history would keep them for a
        reader), checked once against each reader's writer filter; tell each subscription the GIDs of the writers
        here, whose middleware copies it drops; and which publishers need the middleware too."""
        readers: dict[str, list[HotSubscription]] = {}
        counted: dict[str, int] = {}
        for component in self.components:
            for hot in component.hot_subscriptions:
                topic = hot.subscription.topic_name
                counted[topic] = counted.get(topic, 0) + 1
                hot.active = component.started and not component.finished
                if not component.finished:
                    readers.setdefault(topic, []).append(hot)
        writers: dict[str, list] = {}
        for component in self.components:
            for publisher in component.wired_publishers():
                writers.setdefault(publisher.topic_name, []).append(publisher)
                here = readers.get(publisher.topic_name, [])
                publisher.attach(self.deliver)
                publisher.local = tuple(r for r in here if r.writers is None or r.writers.accepts_node(publisher.node))
                publisher.rejecting = tuple(r for r in here if r not in publisher.local)
        for component in self.components:
            for hot in component.hot_subscriptions:
                topic = hot.subscription.topic_name
                hot.watch_local_writers(frozenset(p.gid for p in writers.get(topic, ())))
        self._local_readers = counted
        self._hand_clocks(writers)
        self._refresh_remote()

    def _hand_clocks(self, writers: dict[str, list]) -> None:
        """The sim-time sources of this process's nodes that follow a clock published here stop subscribing to it:
        the publisher sets them (sc_runtime.hot); should it go, they subscribe again."""
        clocks = {topic: publishers[0] for topic, publishers in writers.items()
                  if publishers[0].publisher.msg_type is Clock}
        for component in self.components:
            time_source = component._time_source
            subscription = time_source._clock_sub
            if subscription is not None and subscription.topic_name in clocks:
                self._clock_sources[time_source] = subscription.topic_name
                time_source._clock_sub = None
                component.destroy_subscription(subscription)
        for time_source, topic in list(self._clock_sources.items()):
            if topic not in clocks:  # its publisher is gone
                del self._clock_sources[time_source]
                if time_source.ros_time_is_active:
                    time_source._subscribe_to_clock_topic()
        for topic, publisher in clocks.items():
            publisher.clocks = tuple(s for s, t in self._clock_sources.items() if t == topic)

    def _refresh_remote(self) -> None:
        """A hot publisher publishes through the middleware while it has more matched readers than the hot
        subscriptions of its topic in this process (a reader elsewhere, or one here that is not hot)."""
        local = self._local_readers
        for component in self.components:
            for publisher in component.wired_publishers():
                publisher.set_remote(publisher.publisher.get_subscription_count() > local.get(publisher.topic_name, 0))

    def _loop_figures(self) -> dict[str, float]:
        """Since the first message [s]: the process's CPU time, the CPU time of the loop's own thread (called from it;
        the rest of the process's is the middleware's threads) and the wall time it polled toward real-time
        deadlines (the thread's read first: the process's after it, so never less)."""
        loop = time.thread_time() - self._loop_cpu_at_first_message
        return {"cpu_time": time.process_time() - self._cpu_at_first_message, "loop_cpu_time": loop,
                "polling_time": self.polling_time - self._polling_at_first_message}

    def _first_message(self) -> None:
        self._cpu_at_first_message = time.process_time()
        self._loop_cpu_at_first_message = time.thread_time()
        self._polling_at_first_message = self.polling_time
        for component in self.components:
            component.loop_figures = self._loop_figures

    # -- the end -----------------------------------------------------------------------------------
    def shutdown(self, ack_timeout: float = ACK_TIMEOUT) -> None:
        """Wait (``ack_timeout`` at most, for all together) until every hot sample and report published here
        is acknowledged by its readers, then free the take buffers."""
        deadline = time.monotonic() + ack_timeout
        for component in self.components:
            for publisher in component.hot_publishers:  # (not /diagnostics: a reader stopped elsewhere would use up
                publisher.wait_acked(max(0.0, deadline - time.monotonic()))  # the time the loop's samples need)
            component.reporter.wait_acked(max(0.0, deadline - time.monotonic()))
            for hot in component.hot_subscriptions:
                hot.close()
        for executor in self.executors:
            executor.shutdown(timeout_sec=0.0)
