"""The runtime answers a component's services itself (sc_runtime.services), over DDS, and leaves to rclpy's executor
only what else a node has."""

from __future__ import annotations

import time

import rclpy
from rcl_interfaces.srv import GetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sc_runtime.component import Component
from sc_runtime.services import answer_requests, needs_executor, take_services
from std_msgs.msg import String


def test_the_runtime_answers_a_components_services_and_leaves_the_rest_to_rclpys_executor():
    context = Context()
    rclpy.init(context=context)  # this session's ROS_DOMAIN_ID (conftest), localhost discovery
    node = client_node = executor = None
    try:
        node = Component("services_probe", context=context)
        node.declare_parameter("gain", 2.5)
        take_services(node)
        assert not needs_executor(node)  # its services (the runtime's now) and its publishers' QoS event handlers
        client_node = rclpy.create_node("services_client", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(client_node)  # the client's side only: nothing spins the component's node
        client = client_node.create_client(GetParameters, "/services_probe/get_parameters")
        assert client.wait_for_service(timeout_sec=30.0)
        future = client.call_async(GetParameters.Request(names=["gain"]))
        answered, deadline = 0, time.monotonic() + 30.0
        while not future.done() and time.monotonic() < deadline:
            answered += answer_requests(node)
            executor.spin_once(timeout_sec=0.01)
        assert answered == 1 and future.done()
        assert [v.double_value for v in future.result().values] == [2.5]  # rclpy's own parameter service's answer
        assert answer_requests(node) == 0  # nothing waits
        node.create_subscription(String, "services_probe_topic", lambda _m: None, 10)
        assert needs_executor(node)  # a subscription that is not hot is rclpy's executor's
    finally:
        for n in (node, client_node):
            if n is not None:
                n.destroy_node()
        if executor is not None:
            executor.shutdown(timeout_sec=0.0)
        rclpy.shutdown(context=context)
