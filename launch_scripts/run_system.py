#!/usr/bin/env python3
"""Run one scenario of the slider-crank system as a real distributed system.

One OS process per node (plant_node, foc_node, position_controller_node), each executable
resolved through the ament index exactly as ``ros2 run PKG EXE`` resolves it. The run ends
when the plant has simulated --duration seconds; every process is then stopped cleanly
(also on Ctrl-C or when a node dies), a one-screen summary is printed and the exit code is
non-zero if any node failed. ROS_DOMAIN_ID and discovery settings come from the environment.

    run_system.py --controller adaptive --case load --duration 3 --param controller.k_gain=0.8
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

import yaml

NODES = {  # short name -> (package, executable)
    "recorder": ("sc_bag", "recorder"),
    "plant": ("sc_plant", "plant_node"),
    "foc": ("sc_controller", "foc_node"),
    "controller": ("sc_controller", "position_controller_node"),
}
CHAIN = ("plant", "foc", "controller")  # the lock-step control chain (--pin keeps it on one CPU)
NODE_NAMES = {"plant": "plant_node", "foc": "foc_node", "controller": "position_controller_node",
              "recorder": "recorder"}


RECORDER_NICENESS = 10  # real-time mode: the recorder yields the CPU to the control loop


def executable_path(package: str, executable: str) -> pathlib.Path:
    """``lib/<package>/<executable>`` under the package's ament prefix (what ``ros2 run`` executes)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = pathlib.Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise SystemExit(f"run_system: package {package!r} not found in AMENT_PREFIX_PATH (source env.sh)") from None
    path = prefix / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise SystemExit(f"run_system: no executable {executable!r} in {prefix / 'lib' / package}")
    return path


def parameter_defaults() -> dict[str, dict]:
    """Each node's parameter defaults from the packages' config/*.yaml (to type the --param values)."""
    from sc_controller.config import CONTROLLER_KEY, FOC_KEY, load_config
    from sc_plant.model.params import load_node_config

    return {"plant": load_node_config(), "foc": load_config(FOC_KEY), "controller": load_config(CONTROLLER_KEY)}


def parse_param(text: str, defaults: dict[str, dict]) -> tuple[str, str, object]:
    """'NODE.NAME=VALUE' -> (node, name, value typed like the parameter's default)."""
    try:
        target, raw = text.split("=", 1)
        node, name = target.split(".", 1)
    except ValueError:
        raise SystemExit(f"run_system: --param {text!r} is not NODE.NAME=VALUE") from None
    if node not in ("plant", "foc", "controller"):
        raise SystemExit(f"run_system: --param {text!r}: NODE must be one of plant, foc, controller")
    value = yaml.safe_load(raw)
    default = defaults[node].get(name)
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return node, name, value


def parse_netns(text: str) -> tuple[str, str]:
    """``NODE=NAMESPACE`` of --netns -> (node, namespace), or SystemExit with one line."""
    node, sep, name = text.partition("=")
    if not sep or not name:
        raise SystemExit(f"run_system: --netns {text!r} is not NODE=NAMESPACE")
    if node not in NODES:
        raise SystemExit(f"run_system: --netns NODE must be one of {', '.join(NODES)}, got {node!r}")
    return node, name


def parse_cpus(text: str) -> tuple[str, set[int]]:
    """``NODE=CPU[,CPU...]`` of --cpus -> (node, CPU set), or SystemExit with one line."""
    node, sep, cpus = text.partition("=")
    if node not in NODES or not sep:
        raise SystemExit(f"run_system: --cpus {text!r} is not NODE=CPU[,CPU...] with NODE one of {', '.join(NODES)}")
    try:
        chosen = {int(c) for c in cpus.split(",")}
    except ValueError:
        raise SystemExit(f"run_system: --cpus {text!r}: CPUs are integers, as in plant=0 or recorder=1,2") from None
    available = os.sched_getaffinity(0)
    if not chosen <= available:
        raise SystemExit(f"run_system: --cpus {text!r}: CPU(s) {sorted(chosen - available)} not available "
                         f"(this process may use {sorted(available)})")
    return node, chosen


def pinned_cpus(available: set[int]) -> dict[str, set[int]]:
    """--pin: the control chain (plant, FOC, controller) on one CPU, the recorder on the others.

    In lock-step the three nodes never compute at the same time (each waits for the other's
    answer), so one CPU costs them nothing and saves the cross-CPU wake-up of every message;
    the recorder, which works while they do, gets the rest of the machine. In lock-step the
    chain also runs under SCHED_BATCH (no wake-up preemption): a node that wakes the next one
    by a publish finishes its step and blocks before that one runs, one context switch
    instead of two (``make bench``: a few per cent less CPU per step).
    """
    chain = min(available)
    return {**{node: {chain} for node in CHAIN}, "recorder": available - {chain} or {chain}}


def ros_value(value: object) -> str:
    """A value as it is written after ``-p name:=``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class RunResult:
    """What a run produced: the nodes' reports, exit codes and failures."""

    reports: dict[str, dict] = field(default_factory=dict)
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failures


def node_parameters(args: argparse.Namespace, defaults: dict[str, dict]) -> dict[str, dict[str, object]]:
    """The ROS parameters each node is started with (the recorder's too, when recording)."""
    from sc_plant.model.params import load_cases

    lockstep = args.mode == "lockstep"
    rec = 0 if args.no_record else 1  # the recorder is one more subscriber every publisher waits for
    params: dict[str, dict[str, object]] = {
        "plant": {**load_cases()[args.case], "duration": float(args.duration), "lockstep": lockstep,
                  "expected_state_subscribers": 1 + rec, "expected_joint_subscribers": 1 + rec,
                  "expected_clock_subscribers": 2 + rec,  # foc and controller use sim time
                  "expected_report_subscribers": 1 + rec},
        "foc": {"lockstep": lockstep, "use_sim_time": True, "expected_pwm_subscribers": 1 + rec,
                "expected_report_subscribers": 1 + rec},
        "controller": {"mode": args.controller, "lockstep": lockstep, "use_sim_time": True,
                       "expected_command_subscribers": 1 + rec, "expected_state_subscribers": rec,
                       "expected_report_subscribers": 1 + rec},
    }
    if not args.no_record:
        params["recorder"] = {"output": str(pathlib.Path(args.out).resolve()), "compression": args.compression,
                              "lockstep": lockstep,
                              "expected_report_subscribers": 2}  # run_system and its own subscription
    for text in args.param:
        node, name, value = parse_param(text, defaults)
        params[node][name] = value
    return params


def start_nodes(params: dict[str, dict[str, object]], log_dir: pathlib.Path,
                netns: dict[str, str] | None = None,
                cpus: dict[str, set[int]] | None = None, batch: set[str] = frozenset()) -> dict[str, subprocess.Popen]:
    """Start the node processes: recorder, controller and FOC first, plant (the time master) last.

    ``netns`` maps a node (plant, foc, controller, recorder) to the network namespace it runs in,
    ``cpus`` to the CPUs it may run on (set before the node starts any thread, so all inherit it);
    the nodes in ``batch`` run under SCHED_BATCH (see :func:`pinned_cpus`).
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    procs = {}
    for short in ("recorder", "controller", "foc", "plant"):
        if short not in params:
            continue
        package, executable = NODES[short]
        argv = [str(executable_path(package, executable)), "--ros-args"]
        if netns and short in netns:
            argv = ["ip", "netns", "exec", netns[short], *argv]  # exec's the node: the PID stays its own
        for name, value in params[short].items():
            argv += ["-p", f"{name}:={ros_value(value)}"]
        log = open(log_dir / f"{short}.log", "w")  # noqa: SIM115 - closed with the process
        procs[short] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                        start_new_session=True)
        log.close()
        if cpus and short in cpus:
            os.sched_setaffinity(procs[short].pid, cpus[short])  # exec has happened: one thread so far
        if short in batch:
            os.sched_setscheduler(procs[short].pid, os.SCHED_BATCH, os.sched_param(0))
        if short == "recorder" and not params[short].get("lockstep", True):
            # Real time: the control loop comes first; the recorder takes what CPU is left.
            os.setpriority(os.PRIO_PROCESS, procs[short].pid, RECORDER_NICENESS)
    return procs


def stop_processes(procs: dict[str, subprocess.Popen], timeout: float = 20.0, wait: bool = True) -> None:
    """SIGINT every process still running, then (``wait``) SIGKILL what has not exited after ``timeout``.

    A node may take up to ~6 s to report (RunReporter: 5 s to match its listeners, 1 s for their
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


def run(args: argparse.Namespace) -> RunResult:
    """Run one scenario; return the reports of every node."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sc_interfaces.msg import RunReport
    from sc_plant.lockstep import REPORT_QOS, TOPIC_RUN_REPORT

    defaults = parameter_defaults()
    params = node_parameters(args, defaults)
    netns = dict(parse_netns(text) for text in args.netns)
    cpus = pinned_cpus(os.sched_getaffinity(0)) if args.pin else {}
    cpus.update(parse_cpus(text) for text in args.cpus)
    batch = set(CHAIN) if args.pin and args.mode == "lockstep" else set()
    out = pathlib.Path(args.out)
    result = RunResult()
    interrupted = []
    previous_handlers = {sig: signal.signal(sig, lambda *_: interrupted.append(True))
                         for sig in (signal.SIGINT, signal.SIGTERM)}
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("run_system", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def on_report(msg: RunReport) -> None:
        result.reports[msg.node] = {
            "status": msg.status,
            "published": dict(zip(msg.topics, msg.published, strict=True)),
            "received": dict(zip(msg.input_topics, msg.received, strict=True)),
            "dropped": dict(zip(msg.input_topics, msg.dropped, strict=True)),
            "metrics": dict(zip(msg.metric_names, msg.metric_values, strict=True)),
        }

    node.create_subscription(RunReport, TOPIC_RUN_REPORT, on_report, REPORT_QOS)
    start = time.monotonic()
    procs = start_nodes(params, out / "logs", netns, cpus, batch)
    lost: set[str] = set()  # nodes that died during the run (--keep-going carries on without them)
    try:
        while not interrupted:
            executor.spin_once(timeout_sec=0.05)
            if "plant_node" in result.reports or procs["plant"].poll() is not None:
                break  # the plant has finished (or died)
            dead = [s for s in ("foc", "controller", "recorder")
                    if s in procs and s not in lost and procs[s].poll() is not None]
            if dead:
                result.failures += [f"{NODE_NAMES[s]} exited with code {procs[s].returncode} during the run"
                                    for s in dead]
                lost.update(dead)
                if not args.keep_going:
                    break
            if args.timeout and time.monotonic() - start > args.timeout:
                result.failures.append(f"the run did not end within {args.timeout:g} s")
                break
        if interrupted:
            result.failures.append("interrupted (SIGINT/SIGTERM)")
        # The plant finished (or something failed): wait for its report, then stop the others.
        _spin_for(executor, lambda: "plant_node" in result.reports or procs["plant"].poll() is not None, 5.0)
        nodes = {s: p for s, p in procs.items() if s != "recorder"}
        stop_processes({s: p for s, p in nodes.items() if s != "plant"}, wait=False)
        stop_processes(nodes)
        _spin_for(executor, lambda: all(NODE_NAMES[s] in result.reports for s in nodes), 5.0)
        if "recorder" in procs:  # last, so that it has everything the nodes sent, their reports included
            stop_processes({"recorder": procs["recorder"]}, timeout=30.0)
            _spin_for(executor, lambda: "recorder" in result.reports, 5.0)
    finally:
        stop_processes(procs, timeout=2.0)
        for sig, handler in previous_handlers.items():
            signal.signal(sig, handler)
        node.destroy_node()
        rclpy.shutdown(context=context)
    result.wall_time = time.monotonic() - start
    for short, proc in procs.items():
        result.exit_codes[NODE_NAMES[short]] = proc.returncode
        report = result.reports.get(NODE_NAMES[short])
        if report is None:
            log_lines = (out / "logs" / f"{short}.log").read_text(errors="replace").strip().splitlines()
            last = log_lines[-1].strip() if log_lines else "(no output)"
            if short in lost:  # its death is a failure already: add what it said last
                result.failures.append(f"{NODE_NAMES[short]}: {last}")
            else:
                result.failures.append(f"{NODE_NAMES[short]} sent no report (exit code {proc.returncode}): {last}")
        elif report["status"] != "ok":
            result.failures.append(report["status"])
        elif proc.returncode not in (0, None):
            result.failures.append(f"{NODE_NAMES[short]} exited with code {proc.returncode}")
    (out / "run.json").write_text(json.dumps(
        {"args": vars(args), "parameters": params, "reports": result.reports, "exit_codes": result.exit_codes,
         "failures": result.failures, "wall_time": result.wall_time}, indent=2, default=str))
    return result


def _spin_for(executor, done, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def summary(args: argparse.Namespace, result: RunResult) -> str:
    """The one-screen summary of a run."""
    plant = result.reports.get("plant_node", {}).get("metrics", {})
    ctrl = result.reports.get("position_controller_node", {}).get("metrics", {})
    lines = [f"run: {args.controller} controller, case {args.case}, {args.mode}, "
             f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"]
    if ctrl:
        lines.append(f"  final slider position  {ctrl['final_slider_position']:.5f} m "
                     f"(error {ctrl['final_slider_error'] * 1e3:+.3f} mm)")
        lines.append(f"  final S                {ctrl['final_sliding_surface']:+.4f} 1/s")
        lines.append(f"  peak |iq*|             {ctrl['peak_iq_ref']:.3f} A")
    if plant:
        lines.append(f"  simulated / wall time  {plant['simulated_time']:.3f} s / {plant['wall_time']:.2f} s "
                     f"(real-time factor {plant['real_time_factor']:.2f}; whole run {result.wall_time:.1f} s)")
        if "missed_deadlines" in plant:
            lines.append(f"  real time: rate {plant['achieved_rate']:.0f} Hz, missed deadlines "
                         f"{plant['missed_deadlines']:.0f}, latency p50 {plant.get('latency_p50', 0) * 1e6:.0f} us, "
                         f"p99 {plant.get('latency_p99', 0) * 1e6:.0f} us")
    dropped = {f"{n}:{t}": c for n, r in result.reports.items() for t, c in r["dropped"].items() if c}
    if dropped:
        lines.append(f"  dropped messages       {dropped}")
    lines.append("  result                 " + ("ok" if result.ok else "FAILED: " + "; ".join(result.failures)))
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command line of run_system.py."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", choices=("robust", "adaptive"), default="adaptive")
    parser.add_argument("--case", choices=("nominal", "load", "load_disturbance"), default="nominal")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds (default 3.0)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--out", default="runs/latest",
                        help="run directory: the bag (metadata.yaml + .mcap), logs/ and run.json")
    parser.add_argument("--no-record", action="store_true", help="do not record the run")
    parser.add_argument("--compression", choices=("none", "lz4", "zstd"), default="zstd",
                        help="MCAP chunk compression of the recording")
    parser.add_argument("--param", action="append", default=[], metavar="NODE.NAME=VALUE",
                        help="node parameter (NODE: plant, foc or controller); repeatable")
    parser.add_argument("--keep-going", action="store_true",
                        help="carry on when a node other than the plant dies (it may be restarted by hand)")
    parser.add_argument("--netns", action="append", default=[], metavar="NODE=NAMESPACE",
                        help="run NODE (plant, foc, controller, recorder) in a network namespace "
                             "(see run_multihost.sh); repeatable")
    parser.add_argument("--cpus", action="append", default=[], metavar="NODE=CPU[,CPU...]",
                        help="run NODE (plant, foc, controller, recorder) on these CPUs only; repeatable")
    parser.add_argument("--pin", action="store_true",
                        help="plant, FOC and controller on one CPU, the recorder on the others (--cpus overrides)")
    parser.add_argument("--timeout", type=float, default=0.0, help="wall-clock limit of the whole run [s], 0 = none")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.duration <= 0:
        raise SystemExit("run_system: --duration must be > 0")
    result = run(args)
    print(summary(args, result))
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
