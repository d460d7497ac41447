"""Every run recorded to MCAP: independent readers, zero loss, crash safety, replay."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml
from ament_index_python.packages import get_package_prefix
from conftest import DOMAIN_ID, Probe, _processes_in_domain, pid_of, run_system, start_run_system, wait_for_steps
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sc_bag.bag_reader import Bag, BagError
from sc_interfaces.msg import ControllerState, CurrentCommand
from sc_runtime.messages import from_stamp
from sensor_msgs.msg import JointState

DURATION = 3.0
STEPS = 15000  # 3 s at 5 kHz: samples t_0 ... t_15000
EXPECTED_COUNTS = {"/drive/state": STEPS + 1, "/drive/pwm_command": STEPS + 1, "/joint_states": STEPS // 5 + 1,
                   "/drive/current_command": STEPS // 5 + 1, "/controller/state": STEPS // 5 + 1,
                   "/clock": STEPS // 5 + 1, "/run_report": 3}


def _tool(name: str) -> str:
    return str(pathlib.Path(get_package_prefix("sc_bag")) / "lib" / "sc_bag" / name)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recorded 3 s lock-step run, with a probe receiving what the recorder receives."""
    out = tmp_path_factory.mktemp("adaptive_load_disturbance")
    with Probe("recording_probe") as probe:
        probe.record(JointState, "/joint_states")
        probe.record(ControllerState, "/controller/state")
        probe.record(CurrentCommand, "/drive/current_command")
        result, run = run_system(out, "--controller", "adaptive", "--case", "load_disturbance",
                                 "--duration", str(DURATION),
                                 "--listen", "/joint_states", "--listen", "/controller/state",
                                 "--listen", "/drive/current_command")
    assert result.returncode == 0, result.stdout
    return out, run, probe.messages


def test_zero_loss_every_count_equals_what_the_publisher_sent(recorded):
    bag, run, _ = recorded
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    for topic, n in EXPECTED_COUNTS.items():
        assert counts[topic] == n, topic
    published = {}
    for report in run["reports"].values():
        for topic, n in report["published"].items():
            published[topic] = published.get(topic, 0) + n
    for topic in ("/drive/state", "/drive/pwm_command", "/joint_states", "/drive/current_command",
                  "/controller/state", "/clock"):
        assert counts[topic] == published[topic], topic  # the bag holds every message that was sent
    assert Bag(bag).topic_counts() == {t: n for t, n in counts.items() if n}
    assert meta["custom_data"]["closed_cleanly"] == "true"
    assert meta["message_count"] == sum(counts.values())


def test_rosbags_reads_the_bag_and_decodes_what_the_recorder_received(recorded):
    from sc_bag.verify import verify_bag

    bag, _, live = recorded
    assert verify_bag(bag)["/drive/state"] == EXPECTED_COUNTS["/drive/state"]
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert {c.topic: c.msgcount for c in reader.connections}["/joint_states"] == EXPECTED_COUNTS["/joint_states"]
        joints = [c for c in reader.connections if c.topic == "/joint_states"]
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=joints)]
    assert len(decoded) == len(live["/joint_states"]) == EXPECTED_COUNTS["/joint_states"]
    for ours, theirs in zip(live["/joint_states"], decoded, strict=True):
        assert list(ours.position) == list(theirs.position) and list(ours.velocity) == list(theirs.velocity)
        assert (ours.header.stamp.sec, ours.header.stamp.nanosec) == (theirs.header.stamp.sec,
                                                                      theirs.header.stamp.nanosec)


def test_mcap_ros2_decoder_reads_the_bag_with_the_ros2_profile(recorded):
    bag, _, live = recorded
    path = next(bag.glob("*.mcap"))
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}
        schema = next(s for s in summary.schemas.values() if s.name == "sc_interfaces/msg/ControllerState")
        assert b"MSG: std_msgs/Header" in schema.data and b"MSG: builtin_interfaces/Time" in schema.data
    states = [m.ros_msg for m in read_ros2_messages(str(path), topics=["/controller/state"])]
    assert len(states) == EXPECTED_COUNTS["/controller/state"]
    for ours, theirs in zip(live["/controller/state"], states, strict=True):
        assert (ours.sliding_surface, ours.iq_ref, ours.beta_hat, ours.mode) == (
            theirs.sliding_surface, theirs.iq_ref, theirs.beta_hat, theirs.mode)
    log_times = [m.log_time_ns for m in read_ros2_messages(str(path), topics=["/drive/state"])]
    assert log_times == [k * 200_000 for k in range(STEPS + 1)]  # log time = simulated time


def test_replay_delivers_every_message_in_order_with_its_stamp(recorded):
    bag, _, live = recorded
    with Probe("replay_probe") as probe:
        probe.record(JointState, "/joint_states")
        probe.record(ControllerState, "/controller/state")
        time.sleep(0.5)
        result = subprocess.run([_tool("play"), str(bag), "--rate", "2", "--topics", "/joint_states",
                                 "/controller/state", "--wait-for-subscribers", "30"],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        deadline = time.monotonic() + 20
        while len(probe.messages["/controller/state"]) < EXPECTED_COUNTS["/controller/state"]:
            assert time.monotonic() < deadline, len(probe.messages["/controller/state"])
            time.sleep(0.05)
    for topic in ("/joint_states", "/controller/state"):
        replayed = [from_stamp(m.header.stamp) for m in probe.messages[topic]]
        recorded_stamps = [from_stamp(m.header.stamp) for m in live[topic]]
        assert replayed == recorded_stamps, topic  # every message, in order, with its recorded stamp


def test_replay_window_and_topic_filters(recorded):
    from sc_bag.play import select

    bag, _, _ = recorded
    chosen = select(Bag(bag), ["/joint_states"], 1.0, 2.0, clock=True)
    stamps = [m.log_time for m in chosen]
    assert {m.topic for m in chosen} == {"/joint_states"}
    assert stamps[0] == 1_000_000_000 and stamps[-1] == 2_000_000_000 and len(stamps) == 1001


def test_open_loop_replay_reproduces_the_recorded_current_commands(recorded):
    bag, _, live = recorded
    controller = pathlib.Path(get_package_prefix("sc_controller")) / "lib" / "sc_controller" / \
        "position_controller_node"
    with Probe("open_loop_probe") as probe:
        probe.record(CurrentCommand, "/drive/current_command")
        node = subprocess.Popen([str(controller), "--ros-args", "-p", "mode:=adaptive"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            result = subprocess.run([_tool("play"), str(bag), "--rate", "1", "--topics", "/joint_states",
                                     "--wait-for-subscribers", "30"], capture_output=True, text=True, timeout=120)
            assert result.returncode == 0, result.stderr
            deadline = time.monotonic() + 30
            while len(probe.messages["/drive/current_command"]) < EXPECTED_COUNTS["/drive/current_command"]:
                assert time.monotonic() < deadline, len(probe.messages["/drive/current_command"])
                time.sleep(0.05)
        finally:
            node.send_signal(signal.SIGINT)
            node.communicate(timeout=20)
    replayed = np.array([(from_stamp(m.header.stamp), m.iq_ref) for m in probe.messages["/drive/current_command"]])
    original = np.array([(from_stamp(m.header.stamp), m.iq_ref) for m in live["/drive/current_command"]])
    assert np.array_equal(replayed, original)  # the same commands, bit for bit


def _kill_recorder_mid_run(out: pathlib.Path, sig: int, compression: str, group: bool = False) -> str:
    """Signal the recorder (a process of its own) mid-run; ``group``: with its bag writer (a crash of both)."""
    run = start_run_system(out, "--duration", "30.0", "--compression", compression, "--deployment", "composed",
                           "--recorder-placement", "own")  # (long enough to go on well after the signal)
    try:
        recorder = pid_of("recorder")
        wait_for_steps(out, process="composed")
        time.sleep(3.0)  # several chunks into the run
        if group:
            os.killpg(os.getpgid(recorder), sig)
        else:
            os.kill(recorder, sig)
        stdout, _ = run.communicate(timeout=90)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert _processes_in_domain(DOMAIN_ID) == []
    return stdout


def test_sigint_of_the_recorder_leaves_a_complete_indexed_file(tmp_path):
    stdout = _kill_recorder_mid_run(tmp_path, signal.SIGINT, "lz4")
    assert "recorder exited with code 0 during the run" in stdout  # the run reports the lost recorder
    path = next(tmp_path.glob("*.mcap"))
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.chunk_indexes  # indexed
    assert {c.compression for c in summary.chunk_indexes} == {"lz4"}
    n = summary.statistics.message_count
    assert n > 1000
    meta = yaml.safe_load((tmp_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == n and meta["custom_data"]["closed_cleanly"] == "true"
    with AnyReader([tmp_path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(c.msgcount for c in reader.connections) == n


def test_sigkill_of_the_recorder_alone_its_writer_closes_the_bag_with_all_it_was_handed(tmp_path):
    stdout = _kill_recorder_mid_run(tmp_path, signal.SIGKILL, "zstd")
    assert "recorder exited with code -9 during the run" in stdout
    bag = Bag(tmp_path)  # complete and indexed: no --recover needed
    stamps = [m.log_time for m in bag.raw(["/drive/state"])]
    assert len(stamps) > 1000 and stamps == [k * 200_000 for k in range(len(stamps))]  # a gap-free prefix
    meta = yaml.safe_load((tmp_path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == sum(bag.topic_counts().values())


def test_sigkill_of_the_recorder_and_its_writer_leaves_a_file_readable_up_to_its_last_chunk(tmp_path):
    _kill_recorder_mid_run(tmp_path, signal.SIGKILL, "none", group=True)
    with pytest.raises(BagError, match="--recover"):
        Bag(tmp_path)
    recovered = Bag(tmp_path, recover=True)
    stamps = [m.log_time for m in recovered.raw(["/drive/state"])]
    assert len(stamps) > 1000
    assert stamps == [k * 200_000 for k in range(len(stamps))]  # a gap-free prefix of the run
    strict = subprocess.run([_tool("analyze"), str(tmp_path), "--out", str(tmp_path / "report")],
                            capture_output=True, text=True, timeout=60)
    assert strict.returncode == 2 and len(strict.stderr.strip().splitlines()) == 1
    rescued = subprocess.run([_tool("analyze"), str(tmp_path), "--recover", "--out", str(tmp_path / "report")],
                             capture_output=True, text=True, timeout=60)
    assert rescued.returncode == 0, rescued.stderr
    assert (tmp_path / "report" / f"{tmp_path.name}.png").is_file()
