"""exit_process's clean-up: the shared-memory segments a process owns go, nobody else's."""

import pathlib
import subprocess
import sys
import uuid

CHILD = """
import os, sys
from sc_runtime.process import exit_process
own = os.open(sys.argv[1] + "_el", os.O_RDONLY)  # the owner holds its segment's lock file open
port = os.open(sys.argv[2] + "_el", os.O_RDONLY)  # a port file: every participant's, not to remove
exit_process(7)
"""


def test_a_process_ending_removes_the_segments_it_owns_and_keeps_the_rest():
    tag = uuid.uuid4().hex[:16]
    shm = pathlib.Path("/dev/shm")
    own, other, port = shm / f"fastrtps_{tag}", shm / f"fastrtps_{tag[::-1]}", shm / f"fastrtps_port{tag}"
    files = [own, own.with_name(own.name + "_el"), other, other.with_name(other.name + "_el"), port,
             port.with_name(port.name + "_el")]
    try:
        for path in files:
            path.write_bytes(b"")
        child = subprocess.run([sys.executable, "-c", CHILD, str(own), str(port)], capture_output=True, text=True,
                               timeout=60)
        assert child.returncode == 7, child.stderr
        assert [path.exists() for path in files] == [False, False, True, True, True, True]
    finally:
        for path in files:
            path.unlink(missing_ok=True)
