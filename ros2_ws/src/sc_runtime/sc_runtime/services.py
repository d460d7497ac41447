"""A component's services answered by the runtime, without rclpy's executor.

rclpy's executor builds a wait set of every entity of a node each time it is asked for work: with a node's thirteen
services (its parameters', its lifecycle's, ~/reset_fault, the type description) ~0.25 ms here, whether a request
waits or not, which holds a real-time loop for more than a 5 kHz period. The runtime takes each service's requests
itself instead (a take that finds none costs a few microseconds) and answers them as rclpy's executor would: the
callback with the request and a fresh response, the response sent with the request's header. The services move to
a callback group the executor never runs, so that it no longer waits on them; what else a node has (an action server,
a subscription that is not hot, a timer) is still its work (:func:`needs_executor`). The components' service callbacks
are plain functions (rclpy's parameter and lifecycle services, the components' own): a coroutine is refused.
"""

from __future__ import annotations

import inspect

from rclpy.event_handler import EventHandler
from rclpy.exceptions import InvalidHandle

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


def needs_executor(node) -> bool:
    """Whether ``node`` has work for rclpy's executor besides the runtime's services and hot ports: a subscription,
    timer, client or guard condition it runs, a waitable other than a QoS event handler (an action server)."""
    runs = lambda entity: entity.callback_group.can_execute(entity)  # noqa: E731
    return (any(runs(e) for e in (*node.subscriptions, *node.timers, *node.clients, *node.guards, *node.services))
            or any(not isinstance(w, EventHandler) for w in node.waitables))
