#!/usr/bin/env python3
"""Set or get a node's parameters while it runs, as `ros2 param set/get` do (ros2cli is not installed here).

    param_set.py /position_controller_node k_gain 0.8      # ros2 param set /position_controller_node k_gain 0.8
    param_set.py /plant_node load_mass 1.4
    param_set.py /plant_node load_mass                      # ros2 param get /plant_node load_mass

VALUE is read as YAML (0.8 -> double, 2 -> integer, true -> bool, text -> string), as ros2 param does.
Exit code 0 when set, 1 when the node refused the value (the reason is printed), 2 on bad usage or when
the node is not running (one line on stderr).
"""

from __future__ import annotations

import sys

import yaml


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3) or not argv[0].startswith("/") or not argv[1]:
        print("param_set: usage: param_set.py /NODE NAME [VALUE]  (e.g. /plant_node load_mass 1.4)", file=sys.stderr)
        return 2
    value = None
    if len(argv) == 3:
        try:
            value = yaml.safe_load(argv[2])
        except yaml.YAMLError:
            value = argv[2]
        if isinstance(value, (list, dict)) or value is None:
            print(f"param_set: {argv[2]!r} is not a bool, integer, double or string value", file=sys.stderr)
            return 2
    import rclpy
    from rclpy.parameter import Parameter, parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient
    from sc_runtime.process import use_middleware_profile

    node_name, name = argv[0], argv[1]
    use_middleware_profile()
    rclpy.init()
    node = rclpy.create_node("param_set_client")
    try:
        client = AsyncParameterClient(node, node_name)
        if not client.wait_for_services(timeout_sec=5.0):
            print(f"param_set: node {node_name} not found (is it running, in the ROS_DOMAIN_ID of this shell?)",
                  file=sys.stderr)
            return 2
        if len(argv) == 2:
            future = client.get_parameters([name])
            rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
            values = future.result().values if future.result() else []
            if not values or values[0].type == 0:
                print(f"param_set: {node_name} has no parameter {name}", file=sys.stderr)
                return 2
            print(parameter_value_to_python(values[0]))
            return 0
        future = client.set_parameters([Parameter(name, value=value)])
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        if future.result() is None:
            print(f"param_set: no answer from {node_name} within 10 s (did it stop?)", file=sys.stderr)
            return 2
        result = future.result().results[0]
        if result.successful:
            print("Set parameter successful")
            return 0
        print(f"Setting parameter failed: {result.reason}")
        return 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
