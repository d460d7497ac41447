#!/usr/bin/env python3
"""Send a MoveSlider goal and print its feedback and result, as `ros2 action send_goal --feedback
/position_controller_node/move_slider sc_interfaces/action/MoveSlider "{...}"` does. Ctrl-C cancels it (the slider
decelerates and holds where it stops).

    move_slider.py 0.40 --duration 0.5                          # a minimum-jerk move to X = 0.40 m in 0.5 s
    move_slider.py 0.4425 --profile reciprocate --duration 1 --cycles 4
    move_slider.py 0.40 --start-time 3.0 --node /axis1/position_controller_node

Exit code 0 when the goal succeeded (or was cancelled and held), 1 when it was aborted (refused, preempted,
not settled: the reason is printed), 2 on a bad argument or no such action server.
"""

from __future__ import annotations

import math
import signal
import sys
import time

from sc_runtime.cli import OneLineParser, fail


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="move_slider", description=__doc__.splitlines()[0])
    parser.add_argument("target", type=float, help="target slider position X [m] (reciprocate: the far end)")
    parser.add_argument("--duration", type=float, default=0.0,
                        help="[s] of the move, 0 = a step (reciprocate: a period)")
    parser.add_argument("--profile", choices=("point_to_point", "reciprocate"), default="point_to_point")
    parser.add_argument("--cycles", type=int, default=0, help="reciprocate: how many, 0 = until cancelled")
    parser.add_argument("--tolerance", type=float, default=0.0, help="[m] of final error, 0 = 0.5 mm")
    parser.add_argument("--start-time", type=float, default=0.0, help="[s] of simulated time to start, 0 = now")
    parser.add_argument("--node", default="/position_controller_node", help="the controller's full name")
    parser.add_argument("--quiet", action="store_true", help="print the goal's acceptance and the result only")
    parser.add_argument("--wait", type=float, default=10.0, help="[s] to wait for the action server")
    args = parser.parse_args(argv)
    if args.cycles < 0:
        fail("move_slider", f"--cycles must be >= 0, got {args.cycles}")
    for name in ("target", "duration", "tolerance", "start_time", "wait"):
        if not math.isfinite(getattr(args, name)):
            fail("move_slider", f"--{name.replace('_', '-')} must be a finite number, got {getattr(args, name)}")
    if not args.node.startswith("/"):
        fail("move_slider", f"--node {args.node!r} is not a node's fully qualified name")

    import rclpy
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient
    from sc_interfaces.action import MoveSlider
    from sc_runtime.process import use_middleware_profile

    use_middleware_profile()
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    interrupted = []
    signal.signal(signal.SIGINT, lambda *_: interrupted.append(True))
    node = rclpy.create_node("move_slider_client")
    try:
        client = ActionClient(node, MoveSlider, f"{args.node.rstrip('/')}/move_slider")
        if not client.wait_for_server(timeout_sec=args.wait):
            print(f"move_slider: no action server {args.node.rstrip('/')}/move_slider (is the controller running, "
                  "in this ROS_DOMAIN_ID?)", file=sys.stderr)
            return 2

        def on_feedback(message) -> None:
            f = message.feedback
            if not args.quiet:
                print(f"t {f.stamp.sec + f.stamp.nanosec * 1e-9:8.3f} s  desired {f.desired_position:.5f} m  "
                      f"X {f.position:.5f} m  error {f.error * 1e3:+8.3f} mm  S {f.sliding_surface:+8.3f}  "
                      f"progress {f.progress:5.1%}", flush=True)

        goal = MoveSlider.Goal(profile=args.profile, target_position=args.target, duration=args.duration,
                               cycles=args.cycles, tolerance=args.tolerance, start_time=args.start_time)
        sent = client.send_goal_async(goal, feedback_callback=on_feedback)
        while not sent.done():
            rclpy.spin_once(node, timeout_sec=0.05)
        handle = sent.result()
        if not handle.accepted:
            print("move_slider: the goal was rejected", file=sys.stderr)
            return 1
        print(f"goal accepted with ID: {bytes(handle.goal_id.uuid).hex()}", flush=True)
        result_future = handle.get_result_async()
        cancelling = False
        gone_since = None
        while not result_future.done():
            rclpy.spin_once(node, timeout_sec=0.05)
            if client.server_is_ready():
                gone_since = None
            elif gone_since is None:
                gone_since = time.monotonic()
            elif time.monotonic() - gone_since > 3.0:
                print("move_slider: the action server went away before the goal ended (the run is over?)",
                      file=sys.stderr)
                return 1
            if interrupted and not cancelling:
                cancelling = True
                handle.cancel_goal_async()
                print("move_slider: cancelling: the slider decelerates and holds", flush=True)
        answer = result_future.result()
        r = answer.result
        print(f"result: {r.message}; final error {r.final_error * 1e3:+.3f} mm, tracking RMS "
              f"{r.rms_tracking_error * 1e3:.3f} mm, max {r.max_tracking_error * 1e3:.3f} mm, peak |iq*| "
              f"{r.peak_current:.3f} A")
        return 0 if answer.status in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED) else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
