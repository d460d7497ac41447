"""recorder: writes every topic of a run, raw, into a rosbag2-layout MCAP bag.

    parameters  output (bag directory), compression (none|lz4|zstd), chunk_size [bytes],
                lockstep (QoS of the hot topics), run_metadata (what the run is: a JSON/YAML
                mapping, written into the bag's metadata.yaml custom_data; sc_bag.run_metadata),
                all read-only
    subscribes  every topic of ``sc_bag.topics.RUN_TOPICS``, raw (the CDR bytes as received)
    publishes   /run_report at the end (messages written per topic)
Log time = simulated time: the sample's stamp on the loop topics, the latest such stamp on
the others (/rosout, /parameter_events, /run_report, the MoveSlider action's feedback and
status). The MCAP writing happens in a child process (sc_bag.writer_process), so that a
recorder composed with the nodes costs their loop little more than its takes. On a stop
(SIGINT / SIGTERM) it takes what is still queued (until nothing has come for DRAIN_QUIET or
DRAIN_LIMIT has passed; the other nodes' reports included when they are composed with it),
then closes the bag cleanly (waiting, at the end only, for its writer).
"""

from __future__ import annotations

import pathlib
import resource
import struct
import sys
import time
from collections.abc import Callable

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sc_runtime.component import Component
from sc_runtime.parameters import declare
from sc_runtime.process import component_main
from sc_runtime.qos import LOCKSTEP_QOS, REALTIME_RECORDER_QOS, REPORT_QOS

from sc_bag.bag_writer import COMPRESSION, qos_dict
from sc_bag.msgdef import message_definition
from sc_bag.run_metadata import parse_run_metadata
from sc_bag.topics import (
    ACTION_FEEDBACK,
    ACTION_STATUS,
    RUN_REPORT,
    RUN_TOPICS,
    SIM_STAMPED,
    message_class,
    subscribed_name,
)
from sc_bag.writer_process import BagWriterClient

_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")
_EVENTS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
_STATUS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
_ROSOUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
_NAMES = {1: "keep_last", 2: "keep_all"}, {1: "reliable", 2: "best_effort"}, {1: "transient_local", 2: "volatile"}
DRAIN_QUIET = 0.1  # [s] with nothing new after a stop: the bag is complete
DRAIN_LIMIT = 0.5  # [s] at most after a stop (the run may still be going)


def cdr_stamp_ns(data: bytes) -> int:
    """The builtin_interfaces/Time in the first field of a CDR message, in ns (no full decoding)."""
    sec, nanosec = (_STAMP if data[1] == 1 else _STAMP_BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class Recorder(Component):
    """Subscribes raw to the run's topics and writes what arrives, in arrival order."""

    NODE_NAME = "recorder"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        output = declare(self, "output", "runs/bag", "bag directory to write", read_only=True)
        compression = declare(self, "compression", "zstd", "MCAP chunk compression: none, lz4 or zstd",
                              read_only=True)
        chunk_size = declare(self, "chunk_size", 1 << 18, "MCAP chunk size [bytes]: a crash loses at most one",
                             read_only=True, low=1024)
        lockstep = declare(self, "lockstep", True, "the run's mode (QoS of the loop topics)", read_only=True)
        overwrite = declare(self, "overwrite", False, "replace a bag already in output", read_only=True)
        run_metadata = declare(self, "run_metadata", "", "what the run is (case, controller, ...): a JSON or YAML "
                               "mapping, written into the bag's metadata (custom_data)", read_only=True)
        if compression not in COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSION)}, got {compression!r}")
        custom_data = parse_run_metadata(run_metadata)
        held = [p.name for p in (pathlib.Path(output) / "metadata.yaml", *pathlib.Path(output).glob("*.mcap"))
                if p.exists()]
        if held and not overwrite:
            raise ValueError(f"{output} holds a bag already ({', '.join(held)}): another output, or "
                             f"-p overwrite:=true")
        self.writer = BagWriterClient(output, compression, chunk_size, custom_data)  # writing in its own process
        self.sim_time = 0
        loop_qos = LOCKSTEP_QOS if lockstep else REALTIME_RECORDER_QOS
        qos = {**dict.fromkeys(SIM_STAMPED, loop_qos), RUN_REPORT: REPORT_QOS,
               "/parameter_events": _EVENTS_QOS, "/rosout": _ROSOUT_QOS, "/diagnostics": REPORT_QOS,
               ACTION_FEEDBACK: _EVENTS_QOS, ACTION_STATUS: _STATUS_QOS}  # as rclpy's ActionServer offers them
        self.bag_names: dict[str, str] = {}  # a root name of RUN_TOPICS -> the bag's (this namespace's) name
        # The schemas now, not at each topic's first message (~1 ms each, read from the packages' .msg files: a
        # real-time loop in this process would be late for five periods at each).
        self.definitions = {topic: message_definition(type_name) for topic, type_name in RUN_TOPICS.items()}
        for topic, type_name in RUN_TOPICS.items():
            subscribed = subscribed_name(topic)
            self.bag_names[topic] = self.resolve_topic_name(subscribed)
            self.create_hot_subscription(message_class(type_name), subscribed,
                                         self._taker(topic),
                                         qos[topic], batched=True)
        self._draining_since: float | None = None
        self.writer_cpu_time = 0.0  # [s] of the bag writer's process
        self._last_message = 0.0
        self.drain_wait = self.create_wait(DRAIN_QUIET, lambda: "")  # armed on a stop: quiet -> close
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

    def _taker(self, root_name: str) -> Callable[[bytes], None]:
        """The callback of one topic's subscription: each message into the bag at its log time (a loop topic's stamp,
        the latest such stamp for the others), counted."""
        stamped = root_name in SIM_STAMPED
        topic, writer, received = self.bag_names[root_name], self.writer, self.counts.received

        def take(data: bytes) -> None:
            if topic not in writer.topics:
                writer.add_topic(topic, RUN_TOPICS[root_name], self.definitions[root_name], self._offered_qos(topic))
            if stamped:
                log_time = cdr_stamp_ns(data)
                if log_time > self.sim_time:
                    self.sim_time = log_time
            else:
                log_time = self.sim_time
            writer.write(topic, log_time, data)
            received[topic] += 1
            if self._draining_since is not None and time.monotonic() - self._draining_since < DRAIN_LIMIT:
                self.drain_wait.arm()  # something came: wait DRAIN_QUIET again

        return take

    def on_stop(self) -> None:
        """Take what is still coming, then close (see the module docstring)."""
        self._draining_since = time.monotonic()
        self.drain_wait.arm()

    def on_timeout(self, wait) -> None:
        """Nothing new for DRAIN_QUIET after a stop (or DRAIN_LIMIT passed): close the bag."""
        if wait is not self.drain_wait:
            super().on_timeout(wait)
            return
        self.writer.close()
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # the writer process, now ended
        self.writer_cpu_time = usage.ru_utime + usage.ru_stime
        self.get_logger().info(f"closed the bag: {dict(self.counts.received)}")
        self.finish("ok")

    def diagnostic_values(self, elapsed: float) -> dict[str, object]:
        return {"bag": self.writer.directory, "messages written": sum(self.counts.received.values())}

    def metrics(self) -> dict[str, float]:
        return {"messages": float(sum(self.counts.received.values())), "writer_cpu_time": self.writer_cpu_time}


main = component_main(Recorder)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
