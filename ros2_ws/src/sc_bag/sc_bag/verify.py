"""Check a bag with two independent readers: ``rosbags`` (AnyReader) and the ``mcap_ros2`` decoder.

Both must find the message counts of metadata.yaml, and decode every /controller/state
message (of the bag's axis: /axis1/controller/state in namespace /axis1) to the same field values.
"""

from __future__ import annotations

import pathlib

import yaml


def verify_bag(path: str | pathlib.Path) -> dict[str, int]:
    """Raise AssertionError naming the disagreement; return the per-topic counts."""
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = pathlib.Path(path)
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    expected = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == expected, f"{path}: rosbags counts {counts} != metadata {expected}"
        state_topic = next((t for t in counts if t.endswith("/controller/state")), "/controller/state")
        states = [c for c in reader.connections if c.topic == state_topic]
        theirs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=states)]
    mcap_file = path / meta["relative_file_paths"][0]
    ours = [m.ros_msg for m in read_ros2_messages(str(mcap_file), topics=[state_topic])]
    assert len(ours) == len(theirs) == expected.get(state_topic, 0), f"{path}: {state_topic} counts"
    for a, b in zip(ours, theirs, strict=True):
        assert (a.header.stamp.sec, a.header.stamp.nanosec, a.sliding_surface, a.iq_ref, a.beta_hat) == (
            b.header.stamp.sec, b.header.stamp.nanosec, b.sliding_surface, b.iq_ref, b.beta_hat), path
    return counts
