#!/usr/bin/env python3
"""Clear a node's latched fault, as `ros2 service call /NODE/reset_fault std_srvs/srv/Trigger` does.

    reset_fault.py /plant_node       # the power stage (over-current, PWM watchdog)
    reset_fault.py /foc_node         # the FOC's current-command watchdog

Prints the node's answer. Exit code 0 when cleared (or no fault), 1 when refused (the reason is
printed: the cause is still there), 2 on bad usage or when the service does not answer.
"""

from __future__ import annotations

import sys


def main(argv: list[str]) -> int:
    if len(argv) != 1 or not argv[0].startswith("/") or len(argv[0]) < 2:
        print("reset_fault: usage: reset_fault.py /NODE  (e.g. /plant_node or /foc_node)", file=sys.stderr)
        return 2
    import rclpy
    from sc_runtime.process import use_middleware_profile
    from std_srvs.srv import Trigger

    use_middleware_profile()
    rclpy.init()
    node = rclpy.create_node("reset_fault_client")
    try:
        client = node.create_client(Trigger, f"{argv[0].rstrip('/')}/reset_fault")
        if not client.wait_for_service(timeout_sec=5.0):
            print(f"reset_fault: no service {client.srv_name} (is {argv[0]} running, in the ROS_DOMAIN_ID of this "
                  f"shell?)", file=sys.stderr)
            return 2
        for _ in range(3):  # a server may answer before it has matched our response reader: ask again
            future = client.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=3.0)
            if future.done():
                break
        else:
            print(f"reset_fault: {client.srv_name} did not answer", file=sys.stderr)
            return 2
        answer = future.result()
        print(f"{argv[0]}: {answer.message}")
        return 0 if answer.success else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
