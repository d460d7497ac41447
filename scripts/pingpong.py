#!/usr/bin/env python3
"""The floor of the lock-step exchange: an rclpy round trip between two processes.

``pingpong.py echo`` answers every DriveState on /bench/state with a PwmCommand on
/bench/pwm; ``pingpong.py ping N`` sends N DriveStates, one at a time, and prints the round
trip times as JSON. Same message types and sizes, QoS and wait-set loop as the system.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from sc_interfaces.msg import DriveState, PwmCommand
from sc_runtime.qos import LOCKSTEP_QOS, WAIT_SLICE, HotCallbackGroup, HotLoop, to_stamp, wait_for_subscribers


def main(argv: list[str]) -> int:
    role = argv[0]
    rclpy.init()
    node = rclpy.create_node(f"bench_{role}")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    got: list[bytes] = []
    if role == "echo":
        pub = node.create_publisher(PwmCommand, "/bench/pwm", LOCKSTEP_QOS)
        answer = serialize_message(PwmCommand())

        def on_state(data: bytes) -> None:
            pub.publish(answer)

        sub = node.create_subscription(DriveState, "/bench/state", on_state, LOCKSTEP_QOS, raw=True,
                                       callback_group=HotCallbackGroup())  # as the nodes: only the HotLoop takes it
        hot = HotLoop(node, executor, [sub])
        deadline = time.monotonic() + float(argv[1]) if len(argv) > 1 else None
        while deadline is None or time.monotonic() < deadline:
            hot.take_all()
            hot.wait(WAIT_SLICE)
        return 0
    n = int(argv[1])
    pub = node.create_publisher(DriveState, "/bench/state", LOCKSTEP_QOS)
    sub = node.create_subscription(PwmCommand, "/bench/pwm", got.append, LOCKSTEP_QOS, raw=True,
                                   callback_group=HotCallbackGroup())
    hot = HotLoop(node, executor, [sub])
    wait_for_subscribers(pub, 1, 30.0)
    hot.run_until(lambda: sub.get_publisher_count() > 0, 30.0, "the echo")
    msg = DriveState()
    samples = []
    for k in range(n + 200):
        msg.header.stamp = to_stamp(k * 200_000)
        data = serialize_message(msg)
        start = time.perf_counter()
        pub.publish(data)
        hot.run_until(lambda k=k: len(got) > k, 10.0, "the answer")
        if k >= 200:  # warm-up excluded
            samples.append(time.perf_counter() - start)
    print(json.dumps(samples))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
