"""A component's services answered by the runtime, without rclpy's executor.

rclpy's executor builds a wait set of every entity of a node each time it is asked for work: with a node's thirteen
services (its parameters', its lifecycle's, ~/reset_fault, the type description) ~0.25 ms here, whether a request
waits or not, which holds a real-time loop for more than a 5 kHz period. The runtime takes each service's requests
itself instead (a take that finds none costs a few microseconds) and answers them as rclpy's executor would: the
callback with the request and a fresh response, the response sent with the request's header. The services move to
a callback group the executor never runs, so that it no longer waits on them; what else a node has (an action server,
a subscription that is not hot, a timer) is still its work (:func:`needs_executor`), handed to it only when there is
some (:class:`ExecutorWork`: an action server alone costs its executor ~0.2 ms a serving here, its own wait ~0.08 ms).
The components' service callbacks are plain functions (rclpy's parameter and lifecycle services, the components' own):
a coroutine is refused.
"""

from __future__ import annotations

import inspect

from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from sc_runtime.hot import HotCallbackGroup


class RuntimeServices(HotCallbackGroup):
    """The callback group of the services the runtime answers (rclpy's executor never runs it)."""


def take_services(node) -> None:
    """Move every service of ``node`` into the runtime's group (once it has them all: after its construction)."""
    group = RuntimeServices()
    for service in node.services:
        service.callback_group = group


def answer_requests(node) -> int:
    """Answer every request waiting at a service of ``node`` in the runtime's group; return how many."""
    answered = 0
    for service in node.services:
        if not isinstance(service.callback_group, RuntimeServices):
            continue
        while True:
            try:
                with service.handle:
                    request, header = service.handle.service_take_request(service.srv_type.Request)
            except InvalidHandle:  # destroyed meanwhile
                break
            if header is None:
                break
            response = service.callback(request, service.srv_type.Response())
            if inspect.iscoroutine(response):
                response.close()
                raise TypeError(f"{service.srv_name}: a coroutine service callback, which the runtime does not await")
            service.send_response(response, header)
            answered += 1
    return answered


def _runs(entity) -> bool:
    return entity.callback_group.can_execute(entity)


def _runs_entities(node) -> bool:
    """Whether rclpy's executor runs a subscription, timer, client, guard condition or service of ``node``."""
    return any(map(_runs, (*node.subscriptions, *node.timers, *node.clients, *node.guards, *node.services)))


def needs_executor(node) -> bool:
    """Whether ``node`` has work for rclpy's executor besides the runtime's services and hot ports: a subscription,
    timer, client or guard condition it runs, a waitable other than a QoS event handler (an action server)."""
    return _runs_entities(node) or any(not isinstance(w, EventHandler) for w in node.waitables)


class ExecutorWork:
    """Whether ``node``'s rclpy ``executor`` has anything to run now, found without the executor's wait-set build of
    every entity of the node: a task of it in progress (an action's execute coroutine awaiting its result), or one of
    the node's waitables ready (an action server's request, its goals' expiry) in a wait set of those alone. A node
    with other entities for the executor (a subscription, a timer) is always handed to it, as before."""

    def __init__(self, node, executor) -> None:
        self.node = node
        self.executor = executor
        self._waitables: tuple = ()
        self._wait_set = None

    def pending(self) -> bool:
        """True when the executor has (or may have) work."""
        tasks = getattr(self.executor, "_tasks", None)
        if tasks is None or any(not task.done() for task, _, _ in tasks):
            return True  # (an rclpy that keeps its tasks otherwise: the executor looks itself)
        node = self.node
        if _runs_entities(node):
            return True
        waitables = tuple(w for w in node.waitables if not isinstance(w, EventHandler) and _runs(w))
        if not waitables:
            return False
        try:
            if waitables != self._waitables:
                self._waitables, self._wait_set = waitables, self._new_wait_set(waitables)
            wait_set = self._wait_set
            wait_set.clear_entities()
            for waitable in waitables:
                with waitable:
                    waitable.add_to_wait_set(wait_set)
            wait_set.wait(0)
            return any(waitable.is_ready(wait_set) for waitable in waitables)
        except InvalidHandle:  # destroyed meanwhile: the executor sorts it out
            self._waitables = ()
            return True

    def _new_wait_set(self, waitables: tuple):
        count = waitables[0].get_num_entities()
        for waitable in waitables[1:]:
            count += waitable.get_num_entities()
        return _rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions, count.num_timers,
                              count.num_clients, count.num_services, count.num_events, self.node.context.handle)
