"""The run's processes: each node executable found as ``ros2 run`` finds it, started with the run's parameter
file in its place (network namespace, CPUs, scheduling class), and stopped."""

from __future__ import annotations

import contextlib
import os
import pathlib
import signal
import subprocess
import time

from sc_launch.deployment import COMPOSED_DEFAULT, PROCESSES
from sc_launch.errors import BadArgumentError

RECORDER_NICENESS = 10  # real-time mode: the recorder yields the CPU to the control loop


def executable_path(package: str, executable: str) -> pathlib.Path:
    """``lib/<package>/<executable>`` under the package's ament prefix (what ``ros2 run`` executes)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = pathlib.Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise BadArgumentError(f"package {package!r} not found in AMENT_PREFIX_PATH (source env.sh)") from None
    path = prefix / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise BadArgumentError(f"no executable {executable!r} in {prefix / 'lib' / package}")
    return path


def start_processes(processes: dict[str, tuple[str, ...]], params: dict, params_file: pathlib.Path,
                    log_dir: pathlib.Path, netns: dict[str, str] | None = None,
                    cpus: dict[str, set[int]] | None = None,
                    batch: set[str] = frozenset(), namespace: str = "/") -> dict[str, subprocess.Popen]:
    """Start ``processes`` (see :func:`sc_launch.deployment.deployment_processes`) in their order.

    ``netns`` maps a process (plant, foc, controller, composed, recorder) to the network namespace it
    runs in, ``cpus`` to the CPUs it may run on (set before the node starts any thread, so all inherit
    it); the processes in ``batch`` run under SCHED_BATCH (see :func:`sc_launch.deployment.pinned_cpus`);
    every node runs in ``namespace``. Each process logs to ``log_dir/<process>.log``.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    procs = {}
    for short, nodes in processes.items():
        package, executable, _ = PROCESSES[short]
        # The composed process names its components unless they are its default three.
        components = list(nodes) if executable == "composed" and nodes != COMPOSED_DEFAULT else []
        argv = [str(executable_path(package, executable)), *components, "--ros-args", "--params-file",
                str(params_file), *(("-r", f"__ns:={namespace}") if namespace != "/" else ())]
        if netns and short in netns:
            argv = ["ip", "netns", "exec", netns[short], *argv]  # exec's the node: the PID stays its own
        log = open(log_dir / f"{short}.log", "w")  # noqa: SIM115 - closed with the process
        procs[short] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        start_new_session=True)
        log.close()
        if cpus and short in cpus:
            os.sched_setaffinity(procs[short].pid, cpus[short])  # exec has happened: one thread so far
        if short in batch:
            os.sched_setscheduler(procs[short].pid, os.SCHED_BATCH, os.sched_param(0))
        if short == "recorder" and not params["recorder"].get("lockstep", True):
            # Real time: the control loop comes first; the recorder takes what CPU is left.
            os.setpriority(os.PRIO_PROCESS, procs[short].pid, RECORDER_NICENESS)
    return procs


def stop_processes(procs: dict[str, subprocess.Popen], timeout: float = 20.0, wait: bool = True) -> None:
    """SIGINT every process still running, then (``wait``) SIGKILL what has not exited after ``timeout`` [s].

    A node may take up to ~6 s to report (its report waits up to 5 s for its listeners, 1 s for their
    acknowledgement), then shuts rclpy down; 20 s leaves room for a loaded machine.
    """
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    if not wait:
        return
    deadline = time.monotonic() + timeout
    for proc in procs.values():
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.kill(proc.pid, signal.SIGUSR1)  # the nodes dump every thread's stack to their log on SIGUSR1
            time.sleep(0.5)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def last_line(log_dir: pathlib.Path, short: str) -> str:
    """What process ``short`` logged last (its reason, when it ended at start), without a traceback's frames."""
    lines = (log_dir / f"{short}.log").read_text(errors="replace").strip().splitlines()
    return lines[-1].strip() if lines else "(no output)"
