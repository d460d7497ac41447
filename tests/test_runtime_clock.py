"""A clock published in a process sets the sim-time clocks of the nodes beside it directly (sc_runtime.hot: their
time sources no longer subscribe to it), as rclpy's own /clock callback would: real rclpy nodes in this process
(this session's ROS_DOMAIN_ID, conftest)."""

from __future__ import annotations

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sc_runtime.cdr import encode_clock
from sc_runtime.component import Component
from sc_runtime.executor import HotExecutor
from sc_runtime.qos import LOCKSTEP_QOS


def test_a_clock_published_here_sets_the_sim_time_clocks_beside_it():
    context = Context()
    rclpy.init(context=context)
    nodes = []
    try:
        master = Component("clock_master", context=context)
        nodes.append(master)
        clock = master.create_hot_publisher(Clock, "/clock", LOCKSTEP_QOS)
        follower = Component("clock_follower", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
        nodes.append(follower)
        assert follower._time_source._clock_sub is not None  # (rclpy's: a subscription to /clock)
        runtime = HotExecutor(nodes, context=context)
        assert follower._time_source._clock_sub is None and clock.clocks == (follower._time_source,)
        for stamp_ns in (1_500_000_000, 1_500_200_000, 2_000_000_001):
            clock.publish(encode_clock(stamp_ns))
            now = follower.get_clock().now()
            assert now.nanoseconds == stamp_ns and now.clock_type == follower.get_clock().clock_type
            assert follower._time_source._last_time_set.nanoseconds == stamp_ns  # what a clock added later starts at
        assert master.get_clock().now().nanoseconds > 2_000_000_001  # the master's own clock: system time
        runtime.shutdown(ack_timeout=0.0)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)
