#!/usr/bin/env python3
"""A passive observer: one more process subscribed to /joint_states and /controller/state (as a plot tool
would be), counting what it receives. ``observer.py SECONDS`` prints the counts as JSON when it ends."""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from sc_interfaces.msg import ControllerState
from sc_runtime.qos import LOCKSTEP_QOS
from sensor_msgs.msg import JointState


def main(argv: list[str]) -> int:
    rclpy.init()
    node = rclpy.create_node("bench_observer")
    counts = {"/joint_states": 0, "/controller/state": 0}
    for msg_type, topic in ((JointState, "/joint_states"), (ControllerState, "/controller/state")):
        node.create_subscription(msg_type, topic, lambda _m, t=topic: counts.__setitem__(t, counts[t] + 1),
                                 LOCKSTEP_QOS, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    end = time.monotonic() + float(argv[0])
    try:
        while time.monotonic() < end and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException, _rclpy.RCLError):  # SIGINT / SIGTERM: the bench is done
        pass  # with it (rclpy's handler may have shut the context down inside spin_once: RCLError)
    print(json.dumps(counts), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
