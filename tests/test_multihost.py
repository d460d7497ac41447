"""Several hosts: plant, FOC and controller each in its own network namespace (run_multihost.sh). DDS
discovers and delivers over veth links and a bridge; the lock-step run equals a single-host run of the drive
deployment (plant and FOC in one process) bit for bit, and the namespaces are gone after every exit path. Needs
root (ip netns), as CI has."""

from __future__ import annotations

import os
import re
import signal
import subprocess

import pytest
from conftest import ROOT, run_system, stop, wait_for_steps
from sc_bag.bag_reader import Bag

SCRIPT = ROOT / "launch_scripts" / "run_multihost.sh"
TAG = f"sct{os.getpid() % 10000}"
TOPICS = ["/drive/state", "/drive/pwm_command", "/joint_states", "/drive/current_command", "/controller/state"]


def _namespaces_left() -> list[str]:
    listing = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    return [line.split()[0] for line in listing.splitlines() if line.startswith(f"{TAG}-")]


def _start(out, *args: str) -> subprocess.Popen:
    return subprocess.Popen(["bash", str(SCRIPT), "--out", str(out), *args], env={**os.environ, "SC_NETNS_TAG": TAG},
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _messages(bag_dir) -> dict[str, list[bytes]]:
    bag = Bag(bag_dir)
    return {topic: [m.data for m in bag.raw([topic])] for topic in TOPICS}


@pytest.fixture(autouse=True)
def namespaces_removed():
    yield
    left = _namespaces_left()
    for ns in left:
        subprocess.run(["ip", "netns", "del", ns], check=False)
    assert left == [], f"namespaces left behind: {left}"


def test_multihost_run_equals_the_single_host_run_bit_for_bit(tmp_path):
    """Three hosts against the drive deployment on one, both with the cascade law (the paper's laws have their
    deployments compared in test_closed_loop.py)."""
    proc = _start(tmp_path / "multi", "--duration", "1.0", "--case", "load", "--controller", "cascade")
    try:
        stdout, _ = proc.communicate(timeout=180)
    finally:
        stop(proc)
    assert proc.returncode == 0, stdout
    assert _namespaces_left() == []
    # Each host reached the others over its own interface, and only its subnet is routed.
    traffic = dict((host, (int(rx), int(tx))) for host, rx, tx in
                   re.findall(r"run_multihost: (\w+) eth0 rx_bytes (\d+) tx_bytes (\d+)", stdout))
    assert set(traffic) == {"plant", "foc", "controller"}
    assert all(rx > 100_000 and tx > 100_000 for rx, tx in traffic.values()), traffic
    routes = re.findall(r"run_multihost: routes of \S+: (.*)", stdout)
    assert len(routes) == 4 and all("default" not in r and "via" not in r for r in routes), routes
    # The same run in the drive deployment (plant and FOC in one process, the controller in its own).
    single, _ = run_system(tmp_path / "single", "--duration", "1.0", "--case", "load", "--controller", "cascade",
                           "--deployment", "drive")
    assert single.returncode == 0, single.stdout
    multi, one = _messages(tmp_path / "multi"), _messages(tmp_path / "single")
    assert len(multi["/drive/state"]) == 5001 and len(multi["/joint_states"]) == 1001
    for topic in TOPICS:
        assert multi[topic] == one[topic], topic
    # The drive deployment on two hosts (the drive, the controller): the same bits again, the controller's link across
    # the bridge.
    proc = _start(tmp_path / "two", "--deployment", "drive", "--duration", "1.0", "--case", "load",
                  "--controller", "cascade")
    try:
        stdout, _ = proc.communicate(timeout=180)
    finally:
        stop(proc)
    assert proc.returncode == 0, stdout
    traffic = dict((host, (int(rx), int(tx))) for host, rx, tx in
                   re.findall(r"run_multihost: (\w+) eth0 rx_bytes (\d+) tx_bytes (\d+)", stdout))
    assert set(traffic) == {"drive", "controller"}
    assert all(rx > 50_000 and tx > 50_000 for rx, tx in traffic.values()), traffic
    two = _messages(tmp_path / "two")
    for topic in TOPICS:
        assert two[topic] == one[topic], topic


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_the_run_and_removes_the_namespaces(tmp_path, sig):
    proc = _start(tmp_path, "--duration", "30.0")
    try:
        wait_for_steps(tmp_path, timeout=90)
        assert len(_namespaces_left()) == 4
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)  # Ctrl-C: the whole foreground group
        else:
            proc.send_signal(sig)  # a supervisor stopping the script alone
        stdout, _ = proc.communicate(timeout=60)
    finally:
        stop(proc)
    assert proc.returncode != 0
    assert "interrupted" in stdout
    assert _namespaces_left() == []
    assert any(True for _ in Bag(tmp_path).raw(["/drive/state"]))  # the recording stayed readable


def test_a_failing_run_removes_the_namespaces(tmp_path):
    proc = _start(tmp_path, "--duration", "0.2", "--param", "controller.target_position=0.9")
    try:
        stdout, _ = proc.communicate(timeout=120)
    finally:
        stop(proc)
    assert proc.returncode == 2 and "outside the stroke" in stdout  # refused before any node started
    assert _namespaces_left() == []
