"""recorder: writes every topic of a run, raw, into a rosbag2-layout MCAP bag.

    parameters  output (bag directory), compression (none|lz4|zstd), chunk_size [bytes],
                lockstep (QoS of the hot topics), all read-only
    subscribes  every topic of ``sc_bag.topics.RUN_TOPICS``, raw (the CDR bytes as received)
    publishes   /run_report at the end (messages written per topic)
Log time = simulated time: the sample's stamp on the loop topics, the latest such stamp on
the others (/rosout, /parameter_events, /run_report). SIGINT / SIGTERM close the bag cleanly.
"""

from __future__ import annotations

import struct
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sc_plant.lockstep import (
    LOCKSTEP_QOS,
    REALTIME_RECORDER_QOS,
    REPORT_QOS,
    TOPIC_RUN_REPORT,
    WAIT_SLICE,
    HotCallbackGroup,
    HotLoop,
)
from sc_plant.node_runtime import Counts, RunReporter, declare, init_process

from sc_bag.bag_writer import BagWriter, qos_dict
from sc_bag.msgdef import message_definition
from sc_bag.topics import RUN_TOPICS, SIM_STAMPED, message_class

_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")
_EVENTS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
_ROSOUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
_NAMES = {1: "keep_last", 2: "keep_all"}, {1: "reliable", 2: "best_effort"}, {1: "transient_local", 2: "volatile"}


def cdr_stamp_ns(data: bytes) -> int:
    """The builtin_interfaces/Time in the first field of a CDR message, in ns (no full decoding)."""
    sec, nanosec = (_STAMP if data[1] == 1 else _STAMP_BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class Recorder(Node):
    """Subscribes raw to the run's topics and writes what arrives, in arrival order."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.hot: HotLoop | None = None  # the hot-topic loop, once the run has started
        output = declare(self, "output", "runs/bag", "bag directory to write", read_only=True)
        compression = declare(self, "compression", "zstd", "MCAP chunk compression: none, lz4 or zstd",
                              read_only=True)
        chunk_size = declare(self, "chunk_size", 1 << 18, "MCAP chunk size [bytes]: a crash loses at most one",
                             read_only=True, low=1024)
        lockstep = declare(self, "lockstep", True, "the run's mode (QoS of the loop topics)", read_only=True)
        self.writer = BagWriter(output, compression, chunk_size)
        self.counts = Counts()
        self.reporter = RunReporter(self)
        self.sim_time = 0
        loop_qos = LOCKSTEP_QOS if lockstep else REALTIME_RECORDER_QOS
        qos = {**dict.fromkeys(SIM_STAMPED, loop_qos), TOPIC_RUN_REPORT: REPORT_QOS,
               "/parameter_events": _EVENTS_QOS, "/rosout": _ROSOUT_QOS, "/diagnostics": REPORT_QOS}
        self.hot_group = HotCallbackGroup()  # taken by the HotLoop, never by the executor
        self.subscriptions_ = [
            self.create_subscription(message_class(type_name), topic,
                                     lambda data, t=topic, s=topic in SIM_STAMPED: self._on_message(t, s, data),
                                     qos[topic], raw=True, callback_group=self.hot_group)
            for topic, type_name in RUN_TOPICS.items()]
        self.get_logger().info(f"recording {len(RUN_TOPICS)} topics to {output} ({compression})")

    def _offered_qos(self, topic: str) -> list[dict]:
        """The QoS profiles the topic's publishers offer (rosbag2 metadata form)."""
        profiles = []
        for info in self.get_publishers_info_by_topic(topic):
            q = info.qos_profile
            profiles.append(qos_dict(_NAMES[0].get(int(q.history), "unknown"), int(q.depth),
                                     _NAMES[1].get(int(q.reliability), "unknown"),
                                     _NAMES[2].get(int(q.durability), "unknown")))
        return profiles

    def _on_message(self, topic: str, stamped: bool, data: bytes) -> None:
        if topic not in self.writer.topics:
            self.writer.add_topic(topic, RUN_TOPICS[topic], message_definition(RUN_TOPICS[topic]),
                                  self._offered_qos(topic))
        if stamped:
            log_time = cdr_stamp_ns(data)
            self.sim_time = max(self.sim_time, log_time)
        else:
            log_time = self.sim_time
        self.writer.write(topic, log_time, data)
        self.counts.received[topic] += 1

    def run(self, stop) -> str:
        """Record until stopped, then take what is still queued and close the bag."""
        executor = SingleThreadedExecutor()
        executor.add_node(self)
        hot = self.hot = HotLoop(self, executor, self.subscriptions_)
        while not stop():
            hot.take_all()
            hot.wait(WAIT_SLICE)
        for _ in range(5):  # drain what arrived before the stop (bounded: the run may still be going)
            if not hot.take_all():
                break
            hot.wait(0.02)
        self.writer.close()
        self.get_logger().info(f"closed the bag: {dict(self.counts.received)}")
        return "ok"


def main(args=None) -> int:
    """Entry point of ``ros2 run sc_bag recorder``."""
    stop = init_process(args)
    node = Recorder()
    status = node.run(stop)
    node.reporter.publish(node.counts, status, {"messages": float(sum(node.counts.received.values()))},
                          hot=node.hot)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))

