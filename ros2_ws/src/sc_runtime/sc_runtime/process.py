"""The ``main()`` of every node executable and of the component container: one pattern, written once.

    init rclpy (our own SIGINT/SIGTERM handling: a node finishes its step, reports and closes)
    create the components  (a refused start-up value: one line naming the node and the reason, exit 2)
    HotExecutor(components).spin(stop)
    wait for the reports to be acknowledged, destroy the nodes, shut down; exit 0 if every run was ok, at once

``SC_PROFILE_DIR=DIR`` runs the loop under cProfile (stats to DIR/<first node's name>.prof).
"""

from __future__ import annotations

import atexit
import ctypes
import faulthandler
import os
import pathlib
import signal
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException

from sc_runtime.cli import EXIT_BAD_ARGUMENT
from sc_runtime.component import Component
from sc_runtime.executor import HotExecutor

PROFILE_DIR_ENV = "SC_PROFILE_DIR"
MIDDLEWARE_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
COMPONENTS_GROUP = "sc_runtime.components"  # entry points: component name -> Component class


class StopFlag:
    """Set by SIGINT or SIGTERM, so that the components can finish their step, report and close cleanly."""

    def __init__(self) -> None:
        self.stopped = False
        signal.signal(signal.SIGINT, self._set)
        signal.signal(signal.SIGTERM, self._set)

    def _set(self, signum, frame) -> None:  # noqa: ARG002
        self.stopped = True

    def __call__(self) -> bool:
        return self.stopped


def middleware_profile() -> pathlib.Path:
    """sc_runtime's Fast DDS profile (config/fastdds.xml: reliable writers' heartbeat every 50 ms)."""
    from sc_runtime.config import package_config_path

    return package_config_path("sc_runtime", "fastdds.xml", pathlib.Path(__file__).resolve().parents[1])


def use_middleware_profile() -> None:
    """Point Fast DDS at :func:`middleware_profile` unless the user has a profile file of their own (called before
    the first participant of the process is created, and inherited by the processes it starts)."""
    os.environ.setdefault(MIDDLEWARE_PROFILE_ENV, str(middleware_profile()))


# The kernel's timer slack of the process's threads [ns]: by default a timed wait may end up to 50 us after its
# timeout (a wait set's zero-timeout wait took 64 us here, 14 us with 1 ns; one of 100 us 169 us, 125 us), a quarter
# of a 5 kHz period at every real-time deadline and at every serving of rclpy's executor.
TIMER_SLACK_NS = 1
_PR_SET_TIMERSLACK = 29


def precise_timers() -> bool:
    """Set the calling thread's timer slack to TIMER_SLACK_NS (the threads and processes it creates afterwards inherit
    it: call it first); False where the system has no such setting (not Linux)."""
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, TIMER_SLACK_NS, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def init_process(args: Sequence[str] | None = None) -> StopFlag:
    """rclpy.init without rclpy's signal handlers (ours let the nodes report before shutting down), the timers
    precise (:func:`precise_timers`: before the middleware starts its threads)."""
    precise_timers()
    use_middleware_profile()
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    faulthandler.enable(all_threads=True)  # a crash (SIGSEGV, SIGABRT, ...): every thread's Python stack to the log
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # SIGUSR1: every thread's stack to the log
    return StopFlag()


def _start_error(error: Exception) -> str:
    if isinstance(error, (InvalidParameterValueException, InvalidParameterTypeException)):
        return str(error).splitlines()[0]
    return str(error)


def run_components(factories: Sequence[Callable[[], Component]], args: Sequence[str] | None = None) -> int:
    """Create the components in one process and drive them until their runs are over; the exit code."""
    stop = init_process(args)
    components: list[Component] = []
    for factory in factories:
        try:
            components.append(factory())
        except (ValueError, ParameterException, InvalidParameterValueException, InvalidParameterTypeException) as error:
            name = getattr(factory, "NODE_NAME", getattr(factory, "__name__", "node"))
            print(f"{name}: {_start_error(error)}", file=sys.stderr, flush=True)
            for component in components:
                component.destroy_node()
            rclpy.try_shutdown()
            return EXIT_BAD_ARGUMENT
    runtime = HotExecutor(components)
    directory = os.environ.get(PROFILE_DIR_ENV)
    if directory:
        import cProfile

        profiler = cProfile.Profile()
        try:
            profiler.runcall(runtime.spin, stop)
        finally:
            os.makedirs(directory, exist_ok=True)
            profiler.dump_stats(os.path.join(directory, f"{components[0].get_name()}.prof"))
    else:
        runtime.spin(stop)
    for signum in (signal.SIGINT, signal.SIGTERM):  # stopping already: a late stop signal must not kill the
        signal.signal(signum, signal.SIG_IGN)       # interpreter as it finalizes (it would exit with -2)
    runtime.shutdown()
    ok = all(component.status == "ok" for component in components)
    for component in components:
        component.destroy_node()
    rclpy.try_shutdown()
    return 0 if ok else 1


SHARED_MEMORY = pathlib.Path("/dev/shm")
SEGMENT_PREFIXES = ("fastrtps_", "fastdds_")  # Fast DDS 2's names, and 3's


def _remove_own_shared_memory() -> None:
    """Remove the middleware's shared-memory segments this process still owns, and their lock files. Fast DDS keeps
    a participant's segment while anything still refers to it, often past the participant's deletion, and removes
    it in a static destructor, which :func:`exit_process` skips. The owner alone
    holds a segment's lock file (``<segment>_el``) open, so those are this process's own; the port files
    (``*_port*``) are every participant's on the machine, and stay."""
    for fd in pathlib.Path("/proc/self/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        name = os.path.basename(target)
        owned = name.startswith(SEGMENT_PREFIXES) and name.endswith("_el") and "_port" not in name
        if owned and os.path.dirname(target) == str(SHARED_MEMORY):
            for path in (SHARED_MEMORY / name[:-3], SHARED_MEMORY / name):
                path.unlink(missing_ok=True)


def exit_process(code: int) -> NoReturn:
    """End the process with ``code`` now, its work done (every node destroyed, rclpy shut down, every file it
    wrote closed): Python's exit handlers run, Python's and the C library's output buffers are flushed, and the
    process ends without the interpreter's teardown (the compiled kernels' and the middleware's objects freed one
    by one: ~0.6 s of a composed process, for nothing: docs/performance.md, "The start and the end of a run") and
    without the C library's static destructors, so the middleware's shared-memory segments the process still owns
    are removed here (tests/test_soak.py holds that no run leaves one behind). The destructors are skipped on
    purpose: the C library's ``exit`` ran them while the threads of the libraries they belong to (tracing, logging,
    BLAS, the middleware's watchdog) still ran, and a node process crashed now and then at its very end under load
    (SIGSEGV, or glibc's "malloc_consolidate(): unaligned fastbin chunk detected"), its run done and reported."""
    atexit._run_exitfuncs()
    _remove_own_shared_memory()
    sys.stdout.flush()
    sys.stderr.flush()
    ctypes.CDLL(None).fflush(None)  # the C library's stdio buffers (the middleware's and rcutils' output)
    os._exit(code)


def component_main(component: Callable[[], Component]) -> Callable[..., NoReturn]:
    """The ``main`` of a node's own executable: the component alone in its process."""

    def main(args: Sequence[str] | None = None) -> NoReturn:
        exit_process(run_components([component], sys.argv if args is None else args))

    main.__doc__ = f"Entry point of the {getattr(component, 'NODE_NAME', 'node')} executable."
    return main


def registered_components() -> dict[str, Callable[[], Component]]:
    """Every component the installed packages register (entry point group ``sc_runtime.components``)."""
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=COMPONENTS_GROUP)}


def container_main(argv: Sequence[str] | None = None, default: Sequence[str] = ()) -> int:
    """``container [COMPONENT ...] [--ros-args ...]``: the named components composed in one process."""
    argv = list(sys.argv if argv is None else argv)
    names = [a for a in rclpy.utilities.remove_ros_args(argv)[1:]] or list(default)
    available = registered_components()
    unknown = [n for n in names if n not in available]
    if not names or unknown:
        what = f"unknown component(s) {', '.join(unknown)}" if unknown else "no component named"
        print(f"container: {what}; installed: {', '.join(sorted(available)) or 'none'}", file=sys.stderr)
        return 2
    exit_process(run_components([available[n].load() for n in names], argv))


if __name__ == "__main__":
    sys.exit(container_main())
