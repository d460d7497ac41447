"""System-test fixtures: an isolated ROS domain per test session, process reaping, a DDS probe."""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

ROOT = pathlib.Path(__file__).resolve().parents[1]
RUN_SYSTEM = ROOT / "launch_scripts" / "run_system.py"


_DOMAIN_LOCKS: list[int] = []  # open while this test process runs: its domains are taken


def _take_domain() -> str:
    """A ROS domain (101-220; Fast DDS allows 0-232) that no other test process on this machine has taken.

    Each pytest process (``make test`` runs two workers, pytest-xdist; a developer may run another suite
    beside it) takes its domains with a lock file each, held until it exits: two suites never share a domain,
    so never each other's DDS traffic.
    """
    import fcntl
    import tempfile

    for domain in range(101, 221):
        fd = os.open(os.path.join(tempfile.gettempdir(), f"sc-test-ros-domain-{domain}.lock"),
                     os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _DOMAIN_LOCKS.append(fd)
        return str(domain)
    raise RuntimeError("no free ROS domain between 101 and 220 for the tests")


# This test process's ROS domain, and a second one for two systems side by side.
DOMAIN_ID, OTHER_DOMAIN_ID = _take_domain(), _take_domain()
# Every process a test starts carries this mark in its environment (inherited, also by a process whose parent
# died): what a test left behind is found, and killed, by it, never another suite's processes.
RUN_MARK_NAME, RUN_MARK_VALUE = "SC_TEST_RUN", f"{os.getpid()}-{time.time_ns()}"
RUN_MARK = f"{RUN_MARK_NAME}={RUN_MARK_VALUE}"


def _processes_in_domain(domain: str) -> list[int]:
    """PIDs (other than this one) of this test process's runs whose environment has ROS_DOMAIN_ID=domain."""
    markers = {f"ROS_DOMAIN_ID={domain}".encode(), RUN_MARK.encode()}
    pids = []
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if markers <= set((entry / "environ").read_bytes().split(b"\0")):
                pids.append(int(entry.name))
        except OSError:
            continue
    return pids


def reap_domain(domain: str = DOMAIN_ID) -> list[int]:
    """Kill every process this test process left in ``domain``; return their PIDs."""
    left = _processes_in_domain(domain)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


@pytest.fixture(scope="session", autouse=True)
def ros_domain():
    """Every process of this test session runs in its own ROS domain, discovery on localhost only."""
    os.environ["ROS_DOMAIN_ID"] = DOMAIN_ID
    os.environ[RUN_MARK_NAME] = RUN_MARK_VALUE
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    yield DOMAIN_ID
    reap_domain()


@pytest.fixture(autouse=True)
def no_process_left_behind():
    """Each test stops what it started, also when it fails."""
    yield
    time.sleep(0.2)
    reap_domain()


def wait_for_subscribers(publisher, count: int, timeout: float) -> None:
    """Block (in a test) until ``publisher`` is matched by ``count`` subscriptions."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        assert time.monotonic() < deadline, f"{publisher.topic_name}: {count} subscriber(s) not matched in {timeout} s"
        time.sleep(0.005)


@contextlib.contextmanager
def shared_memory_ports_held(domain: str = DOMAIN_ID, participants: int = 12):
    """Hold, as another process would, the locks of Fast DDS's shared-memory ports of the first ``participants``
    participant ids of ``domain`` that no live participant holds: a participant started meanwhile fails to open its
    port (Fast DDS logs "Failed init_port ... open_and_lock_file failed", as it did in CI when a process elsewhere held
    one) and goes on with another. A port's segment whose lock nobody held is a dead participant's: it is removed
    (as Fast DDS removes one it finds unhealthy), so that the new participant creates the port and meets the lock.
    Yields the ports held; removes the lock files it made."""
    import fcntl

    base = 7400 + 250 * int(domain) + 11  # the RTPS well-known user unicast port of participant 0 (+2 per id)
    held: list[tuple[int, int, pathlib.Path | None]] = []
    try:
        for participant in range(participants):
            port = base + 2 * participant
            segment = pathlib.Path(f"/dev/shm/fastrtps_port{port}")
            lock = segment.with_name(segment.name + "_el")
            made = not lock.exists()
            fd = os.open(lock, os.O_CREAT | os.O_RDONLY, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:  # a live participant's port
                os.close(fd)
                continue
            held.append((port, fd, lock if made else None))
            segment.unlink(missing_ok=True)
        yield [port for port, _, _ in held]
    finally:
        for _, fd, lock in held:
            os.close(fd)
            if lock is not None:
                lock.unlink(missing_ok=True)


def call_main(module: str, args: list[str]) -> subprocess.CompletedProcess:
    """A tool's ``module.main(args)`` called in this process: its exit code, stdout and stderr, as a process of
    it would give them (for the command lines that start nothing: no interpreter to start for each)."""
    import importlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = importlib.import_module(module).main(args)
        except SystemExit as done:
            code = done.code
    return subprocess.CompletedProcess([module, *args], code, out.getvalue(), err.getvalue())


def run_system(out: pathlib.Path, *args: str, timeout: float = 240.0) -> tuple[subprocess.CompletedProcess, dict]:
    """Run launch_scripts/run_system.py to completion; return the process result and its run.json."""
    proc = subprocess.Popen([sys.executable, str(RUN_SYSTEM), "--out", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        stdout, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGTERM)
        try:
            stdout, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, _ = proc.communicate()
        raise AssertionError(f"run_system did not finish in {timeout} s:\n{stdout}") from None
    completed = subprocess.CompletedProcess(proc.args, proc.returncode, stdout, "")
    run_json = out / "run.json"
    return completed, (json.loads(run_json.read_text()) if run_json.exists() else {})


def start_run_system(out: pathlib.Path, *args: str) -> subprocess.Popen:
    """Start run_system.py in the background (the test must wait for or stop it)."""
    return subprocess.Popen([sys.executable, str(RUN_SYSTEM), "--out", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def pid_of(executable: str, timeout: float = 30.0, run: pathlib.Path | None = None) -> int:
    """PID of the process of this test domain running ``executable`` (waits for it to start); with ``run``, the
    one of the run in that directory (its parameter file is there)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for pid in _processes_in_domain(DOMAIN_ID):
            try:
                cmdline = pathlib.Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if run is not None and f"{run}/params.yaml".encode() not in cmdline:
                continue
            if f"/{executable}".encode() in cmdline.split(b"\0")[0] + b"\0" + cmdline:
                return pid
        time.sleep(0.05)
    raise AssertionError(f"{executable} did not start")


def wait_for_steps(out: pathlib.Path, timeout: float = 60.0, process: str = "plant") -> None:
    """Wait until the plant of the run in ``out`` logged that it is stepping (in the log of ``process``: plant, or
    composed)."""
    deadline = time.monotonic() + timeout
    log = out / "logs" / f"{process}.log"
    while not (log.exists() and "stepping" in log.read_text()):
        assert time.monotonic() < deadline, "the plant did not start stepping"
        time.sleep(0.05)
    time.sleep(0.5)


def stop(*procs: subprocess.Popen | None, timeout: float = 20.0) -> None:
    """SIGINT every process still running, then SIGKILL what has not ended within ``timeout`` s."""
    for proc in procs:
        if proc is not None and proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        if proc is None:
            continue
        try:
            proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        except ValueError:  # its pipes were already read to the end
            proc.wait()


# The newest sample only (best effort, keep last 1): a probe that follows a lock-step run's progress does not fall
# behind it (rclpy's executor takes ~0.1-0.2 ms a message, and a composed run publishes several thousand a second).
NEWEST_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


class Probe:
    """An rclpy node in the test process, in its own context, recording topics in a thread."""

    def __init__(self, name: str = "probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list] = {}
        self.lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._running = False

    def record(self, msg_type, topic: str, lockstep: bool = True, qos=None) -> None:
        """Keep every message of ``topic`` (of a lock-step run, or of a real-time one: best effort), or with ``qos``
        what that QoS delivers (NEWEST_QOS: the newest only, for a probe that follows a run's progress)."""
        from sc_runtime.qos import loop_qos

        self.messages[topic] = []

        def keep(msg, topic=topic):
            with self.lock:
                self.messages[topic].append(msg)

        self.node.create_subscription(msg_type, topic, keep, qos or loop_qos(lockstep))

    def __enter__(self) -> Probe:
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        return self

    def _spin(self) -> None:
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, future, timeout: float = 10.0):
        """Wait for a future completed by the spinning thread."""
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from the service")
            time.sleep(0.01)
        return future.result()

    def drain(self, quiet: float = 0.3, limit: float = 30.0) -> None:
        """Until the recorded topics have had nothing new for ``quiet`` [s] (``limit`` at most): what the readers
        still hold is taken (a probe on a loaded machine lags a fast lock-step run by hundreds of samples)."""
        deadline = time.monotonic() + limit
        last = -1
        while time.monotonic() < deadline:
            with self.lock:
                count = sum(len(messages) for messages in self.messages.values())
            if count == last:
                return
            last = count
            time.sleep(quiet)

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self.drain()
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.node.destroy_node()
        self.context.try_shutdown()


# The test files that take longest (make test-durations), started first: with a file per worker the suite ends
# when its last file does, so the long ones go first and the short ones fill in after them, the unit tests of
# ros2_ws/src last.
LONGEST_FIRST = ("test_isolation_and_crashes.py", "test_soak.py", "test_recording.py", "test_closed_loop.py",
                 "test_scripted_goals.py", "test_by_hand.py", "test_failures.py", "test_lifecycle.py",
                 "test_motion.py", "test_link.py", "test_events.py", "test_multihost.py")


def pytest_collection_modifyitems(session, config, items) -> None:  # noqa: ARG001
    """The collected tests in the order above (stable within a file, and among the others)."""
    def rank(item) -> int:
        name = item.path.name
        if name in LONGEST_FIRST:
            return LONGEST_FIRST.index(name)
        return len(LONGEST_FIRST) + ("ros2_ws" in item.path.parts)

    items.sort(key=rank)
