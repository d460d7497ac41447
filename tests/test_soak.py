"""Soak: 20 lock-step runs back to back (composed, every fifth one process per node). Every run passes and
equals the first bit for bit, no process is left behind, no shared-memory segment that a run's processes mapped
is left behind, and neither a node that stays up through all of them (a monitor taking every /drive/state and
/joint_states sample) nor any node's peak memory grows."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest
from conftest import DOMAIN_ID, RUN_MARK, RUN_MARK_NAME, Probe, _processes_in_domain, run_system
from sc_interfaces.msg import DriveState
from sc_runtime.qos import LOCKSTEP_QOS
from sensor_msgs.msg import JointState

RUNS = 20
DURATION = "0.5"


def _rss_mib() -> float:
    for line in pathlib.Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise AssertionError("no VmRSS")


# Collects, until killed, the /dev/shm files mapped by the processes whose environment holds every mark given
# (this test's runs: Fast DDS's segments and port files), into the file named first. A process of its own, so that
# reading every /proc/PID/maps five times a second does not weigh on the memory of the monitor this test measures.
SAMPLER = """
import pathlib, sys, time
out, marks, seen = pathlib.Path(sys.argv[1]), {m.encode() for m in sys.argv[2:]}, set()
while True:
    for entry in pathlib.Path("/proc").iterdir():
        try:
            if entry.name.isdigit() and marks <= set((entry / "environ").read_bytes().split(b"\\0")):
                maps = (entry / "maps").read_text().splitlines()
                seen.update(line.split()[-1] for line in maps if " /dev/shm/" in line)
        except OSError:
            continue
    out.write_text("\\n".join(sorted(seen)))
    time.sleep(0.2)
"""


def _mapped_by_any_process() -> set[str]:
    """The /dev/shm files some live process maps now (another session's, say)."""
    live: set[str] = set()
    for entry in pathlib.Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                maps = (entry / "maps").read_text()
            except OSError:
                continue
            live.update(line.split()[-1] for line in maps.splitlines() if " /dev/shm/" in line)
    return live


@pytest.mark.timeout(900)  # 20 runs: about 2 min alone, 5 min on a loaded machine
def test_twenty_runs_back_to_back(tmp_path):
    before = {str(path) for path in pathlib.Path("/dev/shm").iterdir()}
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_DOMAIN_ID", RUN_MARK_NAME)}
    sampler = subprocess.Popen([sys.executable, "-c", SAMPLER, str(tmp_path / "mapped.txt"),
                                f"ROS_DOMAIN_ID={DOMAIN_ID}", RUN_MARK], env=env)  # (not one of the runs)
    taken = {"/drive/state": 0, "/joint_states": 0}
    ends = {"/drive/state": [0, 0], "/joint_states": [0, 0]}  # samples taken stamped 0 and stamped DURATION
    first, last = (0).to_bytes(8, "little"), (0).to_bytes(4, "little") + (500_000_000).to_bytes(4, "little")
    finals, peaks, monitor_rss = [], {}, []
    with Probe("soak_monitor") as monitor:  # a node that stays up through every run
        for topic, msg_type in (("/drive/state", DriveState), ("/joint_states", JointState)):
            def count(data, topic=topic):
                taken[topic] += 1
                stamp = bytes(data[4:12])  # (sec, nanosec) after the CDR encapsulation
                ends[topic][0] += stamp == first
                ends[topic][1] += stamp == last

            monitor.node.create_subscription(msg_type, topic, count, LOCKSTEP_QOS, raw=True)
        reached = 0  # composed runs whose plant published through the middleware: a reader outside was matched
        for i in range(RUNS):
            out = tmp_path / f"run{i:02d}"
            deployment = "processes" if i % 5 == 4 else "composed"
            result, run = run_system(out, "--duration", DURATION, "--case", "load", "--deployment", deployment)
            assert result.returncode == 0, f"run {i}:\n{result.stdout}"
            assert _processes_in_domain(DOMAIN_ID) == [], f"run {i} left processes behind"
            finals.append(run["reports"]["position_controller_node"]["metrics"]["final_slider_position"])
            for node, report in run["reports"].items():
                peaks.setdefault(node, []).append(report["metrics"]["max_rss_mb"])
            monitor_rss.append(_rss_mib())
            # (composed only: one process per node publishes through the middleware to its peers in any case)
            publications = run["reports"]["plant_node"]["metrics"]["middleware_publications"]
            reached += deployment == "composed" and publications >= 2501
    sampler.kill()
    sampler.wait()
    mapped = set((tmp_path / "mapped.txt").read_text().split()) if (tmp_path / "mapped.txt").exists() else set()
    assert finals == [finals[0]] * RUNS  # deterministic, run after run
    # The monitor took every run that reached it whole, from its first sample (a transient-local reader gets the
    # history the writer kept until it matched) to its last (the writer waits at its end for its readers'
    # acknowledgements). A run reached it when the monitor was matched before the run's process ended: a composed
    # run's plant then publishes through the middleware too, and counts it. On a loaded machine the discovery of the
    # monitor may take longer than a composed run of 0.5 s lives (0.4-2 s, start-up included): that run never reaches
    # it, as it would not with the middleware alone (its writer is gone before they match).
    assert reached >= RUNS // 4, reached  # (of the 16 composed runs)
    for topic, per_run in (("/drive/state", 2501), ("/joint_states", 501)):
        assert reached <= ends[topic][0] == ends[topic][1], (topic, reached, ends)
        assert taken[topic] == ends[topic][0] * per_run, (topic, taken, ends)  # each of those runs whole
    # The monitor's memory after the warm-up runs stays flat (a leak of 1 kB per sample would add ~50 MB).
    assert max(monitor_rss[4:]) - monitor_rss[4] < 8.0, monitor_rss
    for node, values in peaks.items():  # each node's peak memory: the same in run 20 as in run 2 (composed runs)
        composed = [v for i, v in enumerate(values) if i % 5 != 4]
        assert max(composed[1:]) - min(composed[1:]) < 8.0, (node, values)
    assert len(mapped) >= RUNS, mapped  # the sampler saw the runs' segments (each run maps its own)
    # Every run cleaned up its shared memory: none of the segments its participants mapped is left, unless it was
    # there before them or a live process (another test session's) still uses it. Fast DDS's port files
    # (fastrtps_portNNNN and their mutexes sem.fastrtps_portNNNN_mutex) are not a run's own: every participant on
    # the machine that uses the port opens the same file, in any domain (seen twice: fastrtps_port7006, then its
    # mutex, left while other tests killed processes beside the soak), and the next participant reclaims one left
    # by a dead process.
    segments = {path for path in mapped if "fastrtps_port" not in pathlib.Path(path).name}
    assert len(segments) >= RUNS, segments
    left = {path for path in segments if pathlib.Path(path).exists()} - before
    assert left - _mapped_by_any_process() == set()
