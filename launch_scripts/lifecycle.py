#!/usr/bin/env python3
"""Drive a managed node's life cycle, as `ros2 lifecycle get /NODE` and `ros2 lifecycle set /NODE TRANSITION` do.

    lifecycle.py get /plant_node                # unconfigured, inactive, active or finalized
    lifecycle.py set /foc_node configure        # configure, activate, deactivate, cleanup, shutdown
    lifecycle.py set /plant_node activate       # the power stage enabled: the run starts or goes on

plant_node and foc_node are managed (docs/operations.md, "The managed drive"). Prints the state
(reached). Exit code 0 when done, 1 when the node refused the transition (its log says why), 2 on
bad usage, a node that is not running, or a transition its present state does not offer.
"""

from __future__ import annotations

import sys

from sc_runtime.cli import OneLineParser, fail
from sc_runtime.lifecycle_client import TRANSITIONS


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="lifecycle", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    get = sub.add_parser("get", help="print the node's lifecycle state")
    get.add_argument("node", metavar="/NODE")
    put = sub.add_parser("set", help="do a transition")
    put.add_argument("node", metavar="/NODE")
    put.add_argument("transition", choices=TRANSITIONS)
    for p in (get, put):
        p.error = parser.error  # one line for a bad sub-command too
    args = parser.parse_args(argv)
    if not args.node.startswith("/") or len(args.node) < 2:
        fail("lifecycle", f"{args.node!r} is not a node's fully qualified name (e.g. /plant_node)")
    import rclpy
    from sc_runtime.lifecycle_client import LifecycleClient, LifecycleError, TransitionRefusedError
    from sc_runtime.process import use_middleware_profile

    use_middleware_profile()  # and with it Fast DDS's own messages on stderr: stdout is the answer alone
    rclpy.init()
    node = rclpy.create_node("lifecycle_client")
    try:
        client = LifecycleClient(node, args.node)
        try:
            client.wait(5.0)
            if args.command == "get":
                print(f"{args.node}: {client.state()}")
                return 0
            print(f"{args.node}: {client.change(args.transition)}")
            return 0
        except LifecycleError as error:
            print(f"lifecycle: {error}", file=sys.stderr)
            return 1 if isinstance(error, TransitionRefusedError) else 2
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
