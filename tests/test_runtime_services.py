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


def test_an_action_server_is_handed_to_rclpys_executor_only_while_it_has_work():
    """ExecutorWork: nothing ready, no executor serving; a goal request ready, and the goal's execute coroutine in
    progress, the executor runs them; the result out, nothing again."""
    from rclpy.action import ActionClient, ActionServer
    from rclpy.task import Future
    from sc_interfaces.action import MoveSlider
    from sc_runtime.executor import HotExecutor
    from sc_runtime.services import ExecutorWork

    context = Context()
    rclpy.init(context=context)
    node = client_node = server_executor = client_executor = None
    try:
        node = Component("action_probe", context=context)
        take_services(node)
        finished = Future()

        async def execute(goal_handle):
            await finished  # (the controller's moves end in its control loop, as this one from the test)
            goal_handle.succeed()
            return MoveSlider.Result()

        ActionServer(node, MoveSlider, "~/move_slider", execute_callback=execute)
        server_executor = SingleThreadedExecutor(context=context)
        server_executor.add_node(node)
        work = ExecutorWork(node, server_executor)
        assert needs_executor(node) and not work.pending()  # an action server, idle
        client_node = rclpy.create_node("action_client", context=context)
        client_executor = SingleThreadedExecutor(context=context)
        client_executor.add_node(client_node)
        client = ActionClient(client_node, MoveSlider, "/action_probe/move_slider")
        assert client.wait_for_server(timeout_sec=30.0)
        assert not work.pending()
        sent = client.send_goal_async(MoveSlider.Goal())

        def serve_until(done, timeout: float = 30.0) -> int:
            """Serve as the runtime does until ``done()``; how many servings found work."""
            served, deadline = 0, time.monotonic() + timeout
            while not done() and time.monotonic() < deadline:
                if work.pending():
                    served += 1
                    HotExecutor._serve_callbacks(server_executor)
                client_executor.spin_once(timeout_sec=0.01)
            assert done()
            return served

        assert serve_until(sent.done) >= 1 and sent.result().accepted  # the goal request was work
        assert work.pending()  # its execute coroutine awaits the move's end
        result = sent.result().get_result_async()
        finished.set_result(True)
        serve_until(result.done)
        assert result.result().status == 4  # GoalStatus.STATUS_SUCCEEDED
        deadline = time.monotonic() + 10.0
        while work.pending() and time.monotonic() < deadline:  # (the result request answered, the task done)
            HotExecutor._serve_callbacks(server_executor)
        assert not work.pending()
    finally:
        for n in (node, client_node):
            if n is not None:
                n.destroy_node()
        for e in (server_executor, client_executor):
            if e is not None:
                e.shutdown(timeout_sec=0.0)
        rclpy.shutdown(context=context)
