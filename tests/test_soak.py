"""Soak: 20 lock-step runs back to back (composed, every fifth one process per node). Every run passes and
equals the first bit for bit, no process is left behind, no shared-memory segment that a run's processes mapped
is left behind, and neither a node that stays up through all of them (a monitor taking every /drive/state and
/joint_states sample) nor any node's peak memory grows."""

from __future__ import annotations

import pathlib
import threading

import pytest
from conftest import DOMAIN_ID, Probe, _processes_in_domain, run_system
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


def _shm_mapped_by_the_runs(seen: set[str], running: threading.Event) -> None:
    """Collect, while ``running``, the /dev/shm files mapped by this test domain's processes (Fast DDS's segments
    and port files: a run's own, whatever another test session or worker maps beside it)."""
    while running.is_set():
        for pid in _processes_in_domain(DOMAIN_ID):
            try:
                maps = pathlib.Path(f"/proc/{pid}/maps").read_text()
            except OSError:
                continue
            seen.update(line.split()[-1] for line in maps.splitlines() if " /dev/shm/" in line)
        running.wait(0.2)


@pytest.mark.timeout(900)  # 20 runs: about 2 min alone, 5 min on a loaded machine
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


def test_twenty_runs_back_to_back(tmp_path):
    before = {str(path) for path in pathlib.Path("/dev/shm").iterdir()}
    mapped: set[str] = set()
    sampling = threading.Event()
    sampling.set()
    sampler = threading.Thread(target=_shm_mapped_by_the_runs, args=(mapped, sampling), daemon=True)
    sampler.start()
    taken = {"/drive/state": 0, "/joint_states": 0}
    finals, peaks, monitor_rss = [], {}, []
    with Probe("soak_monitor") as monitor:  # a node that stays up through every run
        for topic, msg_type in (("/drive/state", DriveState), ("/joint_states", JointState)):
            def count(_data, topic=topic):
                taken[topic] += 1

            monitor.node.create_subscription(msg_type, topic, count, LOCKSTEP_QOS, raw=True)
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
    sampling.clear()
    sampler.join(timeout=5)
    assert finals == [finals[0]] * RUNS  # deterministic, run after run
    assert taken["/drive/state"] >= RUNS * 2000 and taken["/joint_states"] >= RUNS * 400  # the monitor took them
    # The monitor's memory after the warm-up runs stays flat (a leak of 1 kB per sample would add ~50 MB).
    assert max(monitor_rss[4:]) - monitor_rss[4] < 8.0, monitor_rss
    for node, values in peaks.items():  # each node's peak memory: the same in run 20 as in run 2 (composed runs)
        composed = [v for i, v in enumerate(values) if i % 5 != 4]
        assert max(composed[1:]) - min(composed[1:]) < 8.0, (node, values)
    assert len(mapped) >= RUNS, mapped  # the sampler saw the runs' segments (each run maps its own)
    # Every run cleaned up its shared memory: none that the runs mapped is left, unless it was there before them or
    # a live process (another test session's) still uses it.
    left = {path for path in mapped if pathlib.Path(path).exists()} - before
    assert left - _mapped_by_any_process() == set()
