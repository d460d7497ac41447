"""A rosbag2-layout bag: ``metadata.yaml`` plus one MCAP file, written with the ``mcap`` library.

MCAP profile "ros2", schemas "ros2msg" (full definitions), messages "cdr" as received,
chunked with optional zstd / lz4 chunk compression. Chunks go to the file as they fill, so
a file cut short by a crash stays readable up to its last complete chunk; ``metadata.yaml``
(rosbag2 format version 9) is written when the bag opens and rewritten with the final
counts when it closes; its ``custom_data`` holds ``closed_cleanly`` and the entries the writer
is given (the run's own account: sc_bag.run_metadata). No ROS import: the recorder node feeds it.
"""

from __future__ import annotations

import os
import pathlib
from dataclasses import dataclass

import yaml
from mcap.writer import CompressionType, Writer

COMPRESSION = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}
METADATA_VERSION = 9
CLOSED_CLEANLY = "closed_cleanly"  # the writer's own entry of custom_data: "true" once the file has its index


def check_custom_data(entries: dict) -> None:
    """ValueError unless ``entries`` can go into rosbag2's custom_data beside the writer's own: strings to
    strings, no CLOSED_CLEANLY."""
    for key, value in entries.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f"custom_data maps strings to strings, got {key!r}: {value!r}")
    if CLOSED_CLEANLY in entries:
        raise ValueError(f"{CLOSED_CLEANLY} is the bag writer's own entry")


class _DirectFile:
    """A file whose every write goes straight to the operating system (no user-space buffer).

    The mcap writer hands it each finished chunk; a crash of the process then loses at most
    the chunk being filled, never one already handed over.
    """

    def __init__(self, path: pathlib.Path) -> None:
        self._raw = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in close()

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            view = view[self._raw.write(view):]
        return len(data)

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._raw.close()


@dataclass
class TopicInfo:
    """One topic of the bag."""

    name: str
    type: str  # pkg/msg/Name
    offered_qos_profiles: list[dict]
    channel_id: int | None = None
    count: int = 0


class BagWriter:
    """Write messages of known topics into DIR/metadata.yaml + DIR/DIR-name_0.mcap."""

    def __init__(self, directory: str | pathlib.Path, compression: str = "zstd", chunk_size: int = 1 << 20,
                 library: str = "sc_bag recorder", custom_data: dict[str, str] | None = None) -> None:
        if compression not in COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSION)}, got {compression!r}")
        self.custom_data = dict(custom_data or {})  # beside closed_cleanly in metadata.yaml
        check_custom_data(self.custom_data)
        self.directory = pathlib.Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.mcap_name = f"{self.directory.name}_0.mcap"
        self._file = _DirectFile(self.directory / self.mcap_name)
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=COMPRESSION[compression])
        self._writer.start(profile="ros2", library=library)
        self.topics: dict[str, TopicInfo] = {}
        self._schemas: dict[str, int] = {}
        self.first_time: int | None = None
        self.last_time: int | None = None
        self.closed = False
        self.write_metadata()

    def add_topic(self, name: str, type_name: str, definition: str, offered_qos_profiles: list[dict]) -> None:
        """Declare a topic: its schema and channel go into the MCAP file."""
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=definition.encode())
        topic = TopicInfo(name, type_name, offered_qos_profiles)
        topic.channel_id = self._writer.register_channel(
            topic=name, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": yaml.safe_dump(offered_qos_profiles, sort_keys=False)})
        self.topics[name] = topic

    def write(self, topic: str, log_time: int, data: bytes) -> None:
        """Append one serialized message of ``topic``, stamped ``log_time`` [ns]."""
        info = self.topics[topic]
        self._writer.add_message(info.channel_id, log_time=log_time, data=data, publish_time=log_time,
                                 sequence=info.count)
        info.count += 1
        if self.first_time is None or log_time < self.first_time:
            self.first_time = log_time
        if self.last_time is None or log_time > self.last_time:
            self.last_time = log_time

    def close(self) -> None:
        """Write the MCAP summary and footer, then the final metadata.yaml."""
        if self.closed:
            return
        self._writer.finish()
        self._file.close()
        self.closed = True
        self.write_metadata()

    def metadata(self) -> dict:
        """The rosbag2 metadata of what has been written so far."""
        start = self.first_time or 0
        duration = (self.last_time - self.first_time) if self.first_time is not None else 0
        count = sum(t.count for t in self.topics.values())
        return {"rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.offered_qos_profiles, "type_description_hash": ""},
                 "message_count": t.count}
                for t in self.topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_name],
            "files": [{"path": self.mcap_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {CLOSED_CLEANLY: "true" if self.closed else "false", **self.custom_data},
            "ros_distro": "jazzy",
        }}

    def write_metadata(self) -> None:
        """Write metadata.yaml atomically."""
        tmp = self.directory / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump(self.metadata(), sort_keys=False))
        os.replace(tmp, self.directory / "metadata.yaml")


def qos_dict(history: str, depth: int, reliability: str, durability: str) -> dict:
    """One offered QoS profile in the rosbag2 version-9 metadata form."""
    infinite = {"sec": 9223372036, "nsec": 854775807}  # what rosbag2 writes for "infinite"
    return {"history": history, "depth": depth, "reliability": reliability, "durability": durability,
            "deadline": dict(infinite), "lifespan": dict(infinite), "liveliness": "automatic",
            "liveliness_lease_duration": dict(infinite), "avoid_ros_namespace_conventions": False}
