"""No request a node does not expect ends its process.

rclpy lets an exception raised in a service callback end the executor's spin, and with it the node's
process: a lifecycle ``change_state`` request by transition id alone for a transition the current
state does not offer raises in rclpy's own lifecycle service (the state machine refuses the id), as may
a parameter callback or a node's own service on a request it did not foresee. The runtime wraps every
service callback of every node it drives (:func:`guard_services`): such an exception is logged,
answered as a failure (``success`` false, the reason in ``message``; each parameter refused with the
reason) and counted (``refused_requests``, on /diagnostics), and the node goes on serving.
"""

from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import SetParametersResult


def failure_response(request, response, reason: str):
    """``response`` answered as a failure with ``reason``, whatever its service type."""
    if hasattr(response, "success"):
        response.success = False
    for field in ("message", "reason"):
        if isinstance(getattr(response, field, None), str):
            setattr(response, field, reason)
    if hasattr(response, "results") and hasattr(request, "parameters"):  # SetParameters
        response.results = [SetParametersResult(successful=False, reason=reason) for _ in request.parameters]
    elif isinstance(getattr(response, "result", None), SetParametersResult):  # SetParametersAtomically
        response.result = SetParametersResult(successful=False, reason=reason)
    return response


def guarded(node, name: str, callback: Callable) -> Callable:
    """``callback(request, response)`` of the service ``name`` that answers an exception as a failure."""

    def serve(request, response):
        try:
            return callback(request, response)
        except Exception as error:  # noqa: BLE001 - any request the node did not expect, answered, not fatal
            node.refused_requests += 1
            reason = f"request refused: {type(error).__name__}: {error}"
            node.get_logger().error(f"{name}: {reason}")
            return failure_response(request, response, reason)

    serve.guarded = True
    return serve


def guard_services(node) -> None:
    """Wrap every service callback of ``node`` (its parameter and lifecycle services included), once."""
    if not hasattr(node, "refused_requests"):
        node.refused_requests = 0
    for service in node.services:
        if not getattr(service.callback, "guarded", False):
            service.callback = guarded(node, service.srv_name, service.callback)
