"""sc_bag play BAG: republish a bag's messages on their topics, in order, with /clock.

What ``ros2 bag play --clock`` does: messages keep their recorded bytes (and so their
stamps); --rate 1 replays at recorded speed, 0 as fast as the subscribers acknowledge them
(in windows of --window messages; DDS acknowledges a sample when it is in the reader's queue,
so a subscriber that processes slower than that needs a queue of at least --window or a rate);
--topics, --start and --end [s from the bag's start] select what is replayed. /clock is
published from the messages' log times (--clock-rate per simulated second) unless --no-clock;
a recorded /clock is then not replayed twice. Bad input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import math
import sys
import time

from sc_runtime.cli import OneLineParser, fail

from sc_bag.bag_reader import Bag, BagError

NS = 1_000_000_000


def select(bag: Bag, topics: list[str] | None, start: float | None, end: float | None, clock: bool) -> list:
    """The raw messages to replay, in file order, filtered by topic and time window."""
    messages = list(bag.raw(topics))
    if not messages:
        raise BagError(f"{bag.path}: no messages" + (f" on {', '.join(topics)}" if topics else ""))
    t0 = min(m.log_time for m in messages)
    span = (max(m.log_time for m in messages) - t0) / NS
    for name, value in (("--start", start), ("--end", end)):
        if value is not None and not 0.0 <= value <= span:
            raise BagError(f"{name} {value:g} s is outside the bag, which spans 0 to {span:.3f} s")
    if start is not None and end is not None and end < start:
        raise BagError(f"--end {end:g} s is before --start {start:g} s")
    lo = t0 + round(start * NS) if start is not None else None
    hi = t0 + round(end * NS) if end is not None else None
    chosen = [m for m in messages if (lo is None or m.log_time >= lo) and (hi is None or m.log_time <= hi)
              and not (clock and m.topic == "/clock")]
    if not chosen:
        raise BagError(f"{bag.path}: no message between {start or 0.0:g} and {span if end is None else end:g} s")
    return chosen


def play(bag_path: str, rate: float = 1.0, topics: list[str] | None = None, start: float | None = None,
         end: float | None = None, clock: bool = True, clock_rate: float = 1000.0, wait_for_subscribers: float = 0.0,
         recover: bool = False, window: int = 50, namespace: str | None = None) -> int:
    """Replay (the axis in ``namespace``, on the names it was recorded under); return the number of
    messages published (without /clock)."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sc_runtime.messages import to_stamp
    from sc_runtime.process import use_middleware_profile

    from sc_bag.topics import in_namespace, message_class

    bag = Bag(bag_path, recover=recover, namespace=namespace)
    messages = select(bag, topics, start, end, clock)
    per_topic: dict[str, tuple[str, int]] = {}
    for m in messages:
        type_name, n = per_topic.get(m.topic, (m.type, 0))
        per_topic[m.topic] = (type_name, n + 1)
    use_middleware_profile()
    rclpy.init()
    node = rclpy.create_node("sc_bag_play")
    try:
        publishers = {}
        for topic, (type_name, n) in per_topic.items():
            qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             history=HistoryPolicy.KEEP_LAST, depth=max(10, n))  # nothing overwritten unsent
            publishers[topic] = node.create_publisher(message_class(type_name), in_namespace(topic, bag.namespace), qos)
        clock_pub = node.create_publisher(Clock, in_namespace("/clock", bag.namespace), 10) if clock else None
        if wait_for_subscribers > 0:
            deadline = time.monotonic() + wait_for_subscribers
            while any(p.get_subscription_count() == 0 for p in publishers.values()):
                if time.monotonic() > deadline:
                    missing = [t for t, p in publishers.items() if p.get_subscription_count() == 0]
                    raise BagError(f"no subscriber for {', '.join(missing)} after {wait_for_subscribers:g} s")
                time.sleep(0.01)
        t0 = messages[0].log_time
        wall0 = time.monotonic()
        clock_period = round(NS / clock_rate)
        next_clock = t0
        for i, m in enumerate(messages):
            if rate == 0 and i and i % window == 0:
                for p in publishers.values():
                    p.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
            if rate > 0:
                delay = wall0 + (m.log_time - t0) / NS / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if clock_pub is not None and m.log_time >= next_clock:
                clock_pub.publish(Clock(clock=to_stamp(m.log_time)))
                next_clock = m.log_time + clock_period
            publishers[m.topic].publish(m.data)  # the recorded bytes, unchanged
        for p in publishers.values():
            p.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
        return len(messages)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="sc_bag play", description=__doc__.splitlines()[0])
    parser.add_argument("bag", metavar="BAG")
    parser.add_argument("--rate", type=float, default=1.0, help="replay speed, 0 = as fast as possible")
    parser.add_argument("--topics", nargs="+", help="replay only these topics")
    parser.add_argument("--start", type=float, help="start at this time [s from the bag's start]")
    parser.add_argument("--end", type=float, help="stop after this time [s from the bag's start]")
    parser.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    parser.add_argument("--clock-rate", type=float, default=1000.0, help="/clock messages per simulated second")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="SECONDS",
                        help="wait until every replayed topic has a subscriber")
    parser.add_argument("--recover", action="store_true", help="replay a cut-short file up to where it ends")
    parser.add_argument("--window", type=int, default=50, help="--rate 0: messages between acknowledgement waits")
    parser.add_argument("--namespace", help="the axis to replay in a bag that holds several (e.g. /axis1)")
    args = parser.parse_args(argv)
    for name, value, low in (("--rate", args.rate, 0.0), ("--clock-rate", args.clock_rate, 1e-9),
                             ("--wait-for-subscribers", args.wait_for_subscribers, 0.0)):
        if not (math.isfinite(value) and value >= low):
            fail("play", f"{name} must be a finite number >= {low:g}, got {value}")
    for name, value in (("--start", args.start), ("--end", args.end)):
        if value is not None and not math.isfinite(value):
            fail("play", f"{name} must be a finite number of seconds, got {value}")
    try:
        n = play(args.bag, args.rate, args.topics, args.start, args.end, not args.no_clock, args.clock_rate,
                 args.wait_for_subscribers, args.recover, max(1, args.window), args.namespace)
    except BagError as error:
        print(f"play: {error}", file=sys.stderr)
        return 2
    print(f"play: published {n} messages")
    return 0


if __name__ == "__main__":
    sys.exit(main())
