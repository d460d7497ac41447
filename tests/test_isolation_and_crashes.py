"""Two systems on two ROS domains at once; the recorder killed at random moments, ten times."""

from __future__ import annotations

import os
import pathlib
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import (
    DOMAIN_ID,
    OTHER_DOMAIN_ID,
    RUN_SYSTEM,
    _processes_in_domain,
    pid_of,
    reap_domain,
    start_run_system,
    wait_for_steps,
)
from mcap.stream_reader import StreamReader
from sc_bag.analyze import load_run
from sc_bag.bag_reader import Bag
from sc_system.reference_loop import make_setup, run_reference

CHUNK = 1 << 18  # the recorder's default chunk size [bytes]


def _start_in_domain(domain: str, out: pathlib.Path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=domain)
    return subprocess.Popen([sys.executable, str(RUN_SYSTEM), "--out", str(out), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_two_systems_on_two_domains_do_not_cross_talk(tmp_path):
    other = OTHER_DOMAIN_ID
    runs = {"a": (DOMAIN_ID, ("adaptive", "nominal")), "b": (other, ("robust", "load_disturbance"))}
    procs = {}
    try:
        for name, (domain, (controller, case)) in runs.items():
            procs[name] = _start_in_domain(domain, tmp_path / name, "--controller", controller, "--case", case,
                                           "--duration", "1.0")
        for proc in procs.values():
            stdout, _ = proc.communicate(timeout=240)
            assert proc.returncode == 0, stdout
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        reap_domain(other)
    for name, (_, (controller, case)) in runs.items():
        counts = Bag(tmp_path / name).topic_counts()
        assert counts["/drive/state"] == 5001 and counts["/joint_states"] == 1001  # its own messages, no more
        run = load_run(tmp_path / name)
        assert run.mode == controller and set(run.series["target_position"]) == {0.4425}
        ref = run_reference(make_setup(controller, case), 1.0)
        assert np.array_equal(run.series["crank_angle"], ref["crank_angle"])  # equals its solo run bit for bit
    assert _processes_in_domain(DOMAIN_ID) == [] and _processes_in_domain(other) == []


def _complete_prefix(path: pathlib.Path) -> tuple[int, int]:
    """(end offset of the last complete record, number of chunks) of a possibly cut-short MCAP file."""
    end, chunks = 8, 0
    with open(path, "rb") as stream:
        reader = StreamReader(stream, skip_magic=False)
        try:
            for record in reader.records:
                end = stream.tell()
                chunks += type(record).__name__ == "Chunk"
        except Exception:  # the cut: a record that ends past the end of the file
            pass
    return end, chunks


def _kill_the_recorder_at_random(out: pathlib.Path, namespace: str, compression: str, delay: float) -> None:
    """A run in ``namespace`` whose recorder and bag writer are killed ``delay`` [s] after it began stepping (the
    run ends when its recorder dies)."""
    # The recorder in a process of its own beside the composed nodes (the long duration only keeps the run going
    # past the kill whatever the machine's speed).
    run = start_run_system(out, "--duration", "30.0", "--compression", compression, "--namespace", namespace,
                           "--deployment", "composed", "--recorder-placement", "own")
    try:
        recorder = pid_of("recorder", run=out)
        wait_for_steps(out, process="composed")
        time.sleep(delay)
        os.killpg(os.getpgid(recorder), signal.SIGKILL)  # the recorder and its bag writer: a crash of both
        run.communicate(timeout=90)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()


@pytest.mark.timeout(900)  # ten runs, each killed at a random moment
def test_sigkill_of_the_recorder_at_random_moments_loses_at_most_the_last_chunk(tmp_path):
    """Ten runs, two at a time (each in a namespace of its own: two axes of one domain), each recorder killed
    at a random moment: every bag is readable up to its last complete chunk, a gap-free prefix of the run."""
    from concurrent.futures import ThreadPoolExecutor

    rng = random.Random(20261212)
    attempts = [(tmp_path / f"kill_{attempt}", f"/kill{attempt}", rng.choice(["zstd", "lz4", "none"]),
                 rng.uniform(0.2, 2.5)) for attempt in range(10)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(lambda a: _kill_the_recorder_at_random(*a), attempts))
    for attempt, (out, *_) in enumerate(attempts):
        path = next(out.glob("*.mcap"))
        end, chunks = _complete_prefix(path)
        assert path.stat().st_size - end < CHUNK + 4096, attempt  # only a chunk being written can be lost
        bag = Bag(out, recover=True)
        recovered = {}
        for topic, period in (("/drive/state", 200_000), ("/joint_states", 1_000_000)):
            stamps = [m.log_time for m in bag.raw([topic])]
            assert stamps == [k * period for k in range(len(stamps))], (attempt, topic)  # a gap-free prefix
            recovered[topic] = len(stamps)
        assert chunks == 0 or recovered["/drive/state"] > 0, attempt  # what is in complete chunks is read
    assert _processes_in_domain(DOMAIN_ID) == []
