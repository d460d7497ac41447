#!/usr/bin/env python3
"""Run one scenario of the slider-crank system as a real distributed system.

--deployment processes: one OS process per node (plant_node, foc_node, position_controller_node);
--deployment composed: the three nodes in one process (``ros2 run sc_system composed``). Every
executable is resolved through the ament index exactly as ``ros2 run PKG EXE`` resolves it, and
every process loads the run's parameter file (OUT/params.yaml, a section per node). The run ends
when the plant has simulated --duration seconds; every process is then stopped cleanly (also on
Ctrl-C or when a node dies) and a one-screen summary is printed. Exit code: 0 ok, 1 a node failed,
2 a bad argument (one line, nothing started), 3 the drive tripped or a watchdog fired (the
result line says when and why). ROS_DOMAIN_ID and discovery settings come from the environment.

    run_system.py --controller adaptive --case load --duration 3 --param controller.k_gain=0.8
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import pathlib
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import yaml

PROCESSES = {  # process -> (package, executable, the nodes it hosts)
    "recorder": ("sc_bag", "recorder", ("recorder",)),
    "plant": ("sc_plant", "plant_node", ("plant_node",)),
    "foc": ("sc_controller", "foc_node", ("foc_node",)),
    "controller": ("sc_controller", "position_controller_node", ("position_controller_node",)),
    "composed": ("sc_system", "composed", ("plant_node", "foc_node", "position_controller_node")),
}
CHAIN = ("plant", "foc", "controller")  # the lock-step control chain (--pin keeps it on one CPU)
NODE_NAMES = {"plant": "plant_node", "foc": "foc_node", "controller": "position_controller_node",
              "recorder": "recorder"}
DEPLOYMENTS = {"processes": ("recorder", "controller", "foc", "plant"),  # start order: the time master last
               "composed": ("recorder", "composed")}
EXIT_OK, EXIT_FAILED, EXIT_BAD_ARGUMENT, EXIT_TRIPPED = 0, 1, 2, 3

START_TIMEOUT = 30.0  # [s] the plant waits for every peer of a run_system run before it fails the run
RECORDER_NICENESS = 10  # real-time mode: the recorder yields the CPU to the control loop


class BadArgumentError(Exception):
    """A command-line value that cannot be used: one line, exit code 2, nothing started."""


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


def node_parameter_tables() -> dict[str, tuple[dict, Callable[[dict], None]]]:
    """NODE -> (name -> Spec, check of a whole setting), for plant, foc and controller (sc_system.parameters)."""
    from sc_system.parameters import node_parameter_tables as tables

    return tables()


def parse_param(text: str, tables: dict) -> tuple[str, str, object]:
    """'NODE.NAME=VALUE' -> (node, name, value of the parameter's type), or BadArgumentError with the reason."""
    from sc_runtime.parameters import check_value

    try:
        target, raw = text.split("=", 1)
        node, name = target.split(".", 1)
    except ValueError:
        raise BadArgumentError(f"--param {text!r} is not NODE.NAME=VALUE") from None
    if node not in tables:
        raise BadArgumentError(f"--param {text!r}: NODE must be one of plant, foc, controller")
    specs = tables[node][0]
    if name not in specs:
        raise BadArgumentError(f"--param {text!r}: {NODE_NAMES[node]} has no parameter {name!r}")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    if specs[name].type is float and isinstance(value, str):
        with contextlib.suppress(ValueError):
            value = float(value)  # nan, inf
    if specs[name].type is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if specs[name].type is str and value is not None and not isinstance(value, str):
        value = raw
    reason = check_value(specs[name], value)
    if reason:
        raise BadArgumentError(f"--param {text!r}: {name} {reason}")
    return node, name, value


def parse_netns(text: str) -> tuple[str, str]:
    """``NODE=NAMESPACE`` of --netns -> (process, namespace), or BadArgumentError with one line."""
    node, sep, name = text.partition("=")
    if not sep or not name:
        raise BadArgumentError(f"--netns {text!r} is not NODE=NAMESPACE")
    if node not in PROCESSES:
        raise BadArgumentError(f"--netns NODE must be one of {', '.join(PROCESSES)}, got {node!r}")
    return node, name


def parse_cpus(text: str) -> tuple[str, set[int]]:
    """``NODE=CPU[,CPU...]`` of --cpus -> (process, CPU set), or BadArgumentError with one line."""
    node, sep, cpus = text.partition("=")
    if node not in PROCESSES or not sep:
        raise BadArgumentError(f"--cpus {text!r} is not NODE=CPU[,CPU...] with NODE one of {', '.join(PROCESSES)}")
    try:
        chosen = {int(c) for c in cpus.split(",")}
    except ValueError:
        raise BadArgumentError(f"--cpus {text!r}: CPUs are integers, as in plant=0 or recorder=1,2") from None
    available = os.sched_getaffinity(0)
    if not chosen <= available:
        raise BadArgumentError(f"--cpus {text!r}: CPU(s) {sorted(chosen - available)} not available "
                          f"(this process may use {sorted(available)})")
    return node, chosen


def pinned_cpus(available: set[int]) -> dict[str, set[int]]:
    """--pin: the control chain (plant, FOC, controller, or their composed process) on one CPU, the
    recorder on the others.

    In lock-step the three nodes never compute at the same time (each waits for the other's
    answer), so one CPU costs them nothing and saves the cross-CPU wake-up of every message;
    the recorder, which works while they do, gets the rest of the machine. In lock-step the
    chain also runs under SCHED_BATCH (no wake-up preemption): a node that wakes the next one
    by a publish finishes its step and blocks before that one runs, one context switch
    instead of two (``make bench``: a few per cent less CPU per step).
    """
    chain = min(available)
    return {**{node: {chain} for node in (*CHAIN, "composed")}, "recorder": available - {chain} or {chain}}


@dataclass
class RunResult:
    """What a run produced: the nodes' reports, exit codes, failures and the drive's trips."""

    reports: dict[str, dict] = field(default_factory=dict)
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    goals: list[dict] = field(default_factory=list)  # --goals: each goal and its result (goal_outcomes)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def trips(self) -> list[str]:
        """Every trip or watchdog of the run: "<node> at <t> s: <reason>"."""
        return [f"{node} at {line}" for node, report in self.reports.items() for line in report.get("faults", [])]

    @property
    def exit_code(self) -> int:
        """0 ok, 1 a node failed, 3 the run went through but the drive tripped or a watchdog fired."""
        if self.failures:
            return EXIT_FAILED
        return EXIT_TRIPPED if self.trips else EXIT_OK


def node_parameters(args: argparse.Namespace, tables: dict) -> dict[str, dict[str, object]]:
    """The ROS parameters each node is started with (the recorder's too, when recording), checked."""
    from sc_plant.config import load_cases

    lockstep = args.mode == "lockstep"
    rec = 0 if args.no_record else 1  # the recorder is one more subscriber every publisher waits for
    params: dict[str, dict[str, object]] = {
        "plant": {**load_cases()[args.case], "duration": float(args.duration), "lockstep": lockstep,
                  "start_timeout": START_TIMEOUT, "autostart": False,  # run_system drives the transitions
                  "expected_state_subscribers": 1 + rec, "expected_joint_subscribers": 1 + rec,
                  "expected_clock_subscribers": 2 + rec,  # foc and controller use sim time
                  "expected_report_subscribers": 1 + rec},
        "foc": {"lockstep": lockstep, "use_sim_time": True, "expected_pwm_subscribers": 1 + rec, "autostart": False,
                "expected_report_subscribers": 1 + rec},
        "controller": {"mode": args.controller, "lockstep": lockstep, "use_sim_time": True,
                       "expected_command_subscribers": 1 + rec, "expected_state_subscribers": rec,
                       "expected_report_subscribers": 1 + rec},
    }
    if not args.no_record:
        params["recorder"] = {"output": str(pathlib.Path(args.out).resolve()), "compression": args.compression,
                              "lockstep": lockstep,
                              "expected_report_subscribers": 2}  # run_system and its own subscription
    overrides: dict[str, dict[str, object]] = {}
    for text in args.param:
        node, name, value = parse_param(text, tables)
        params[node][name] = value
        overrides.setdefault(NODE_NAMES[node], {})[name] = value
    if not args.no_record:  # what the run is, into the bag's metadata (custom_data), for sc_bag analyze
        params["recorder"]["run_metadata"] = json.dumps({
            "case": args.case, "controller": params["controller"]["mode"], "deployment": args.deployment,
            "mode": args.mode, "duration": float(args.duration), "parameters": overrides})
    # One value for the run: the controller keeps its current limit below the power stage's trip of this run.
    params["controller"].setdefault("drive_current_limit", params["plant"].get(
        "drive_current_limit", tables["plant"][0]["drive_current_limit"].default))
    if args.goals and not any(text.startswith("controller.target_position=") for text in args.param):
        params["controller"]["target_position"] = initial_slider_position(params["plant"], tables["plant"][0])
    for node, (specs, check) in tables.items():  # the whole setting of each node, as the node will check it
        values = {name: spec.default for name, spec in specs.items()}
        values.update(params[node])
        try:
            check(values)
        except ValueError as error:
            given = [text for text in args.param if text.startswith(f"{node}.")]
            raise BadArgumentError(f"{NODE_NAMES[node]}: {error}" + (f" (with {' '.join(given)})" if given else "")) \
                from None
    return params


def initial_slider_position(plant: dict[str, object], specs: dict) -> float:
    """--goals: the slider's position at the plant's initial crank angle [m] (it holds there until a goal)."""
    from sc_model.mechanism import slider_position
    from sc_model.params import params_from_mapping

    values = {**{name: spec.default for name, spec in specs.items()}, **plant}
    try:
        return slider_position(float(values["initial_crank_angle"]), params_from_mapping(values))
    except (ValueError, TypeError, KeyError):
        return math.nan  # a bad plant setting: the plant's own check (before the controller's) says what is wrong


def scripted_goals(args: argparse.Namespace, params: dict, tables: dict) -> list:
    """--goals FILE: its goals (sc_controller.goals.load_goals), checked against the controller's nominal model."""
    if not args.goals:
        return []
    from sc_controller.config import nominal_params
    from sc_controller.goals import load_goals

    values = {**{name: spec.default for name, spec in tables["controller"][0].items()}, **params["controller"]}
    try:
        return load_goals(args.goals, nominal_params(values))
    except ValueError as error:
        raise BadArgumentError(f"--goals {error}") from None


GOAL_DISCOVERY_SETTLE = 0.5  # [s] between finding the action server and sending it the goals


class GoalError(Exception):
    """The scripted goals could not be sent (the controller's action server did not come)."""


def send_goals(node, executor, namespace: str, goals: list, recording: bool, alive: Callable[[], bool],
               timeout: float = START_TIMEOUT) -> list[dict]:
    """--goals: send every goal to the controller's ~/move_slider before the run starts (each begins at its
    start_time, so the run is deterministic); once the recorder hears the action's topics. Returns per goal a
    record whose "future" completes with its result."""
    from rclpy.action import ActionClient
    from sc_interfaces.action import MoveSlider
    from sc_runtime.topics import TOPIC_MOVE_SLIDER

    name = f"{namespace.rstrip('/')}/{TOPIC_MOVE_SLIDER}"
    client = ActionClient(node, MoveSlider, name)
    listeners = 2 if recording else 1  # this client, and the recorder

    def ready() -> bool:
        return client.server_is_ready() and all(node.count_subscribers(f"{name}/_action/{topic}") >= listeners
                                                for topic in ("feedback", "status"))

    _spin_for(executor, lambda: ready() or not alive(), timeout)
    if not ready():
        raise GoalError(f"the action server {name} (or the recorder's subscription to it) did not come within "
                        f"{timeout:g} s")
    # The server's side of the discovery may lag this side's on a loaded machine: Fast DDS drops a response to a
    # client whose reader the server has not matched yet ("failed to send response (timeout)").
    _spin_for(executor, lambda: False, GOAL_DISCOVERY_SETTLE)
    sent = [client.send_goal_async(MoveSlider.Goal(**goal._asdict())) for goal in goals]
    _spin_for(executor, lambda: all(f.done() for f in sent) or not alive(), timeout)
    records = []
    for goal, future in zip(goals, sent, strict=True):
        if not future.done() or not future.result().accepted:
            raise GoalError(f"the goal {goal} was not accepted")
        records.append({"goal": goal._asdict(), "future": future.result().get_result_async()})
    return records


GOAL_STATUS = {4: "succeeded", 5: "canceled", 6: "aborted"}


def goal_outcomes(records: list[dict]) -> list[dict]:
    """The goals with their results (status, message, errors [m], peak current [A]) for run.json."""
    outcomes = []
    for record in records:
        future, entry = record["future"], {"goal": record["goal"]}
        if future.done():
            response = future.result()
            r = response.result
            entry.update(status=GOAL_STATUS.get(response.status, str(response.status)), message=r.message,
                         final_error=r.final_error, rms_tracking_error=r.rms_tracking_error,
                         max_tracking_error=r.max_tracking_error, peak_current=r.peak_current)
        else:
            entry.update(status="unfinished", message="still running or waiting when the run ended")
        outcomes.append(entry)
    return outcomes


def write_params_file(params: dict[str, dict[str, object]], path: pathlib.Path,
                      namespace: str = "/") -> pathlib.Path:
    """The run's parameters as one ROS 2 parameter file, a section per node by its fully qualified name
    (what every process loads)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    prefix = namespace.rstrip("/")
    path.write_text(yaml.safe_dump({f"{prefix}/{NODE_NAMES[short]}": {"ros__parameters": values}
                                    for short, values in params.items()}, sort_keys=False))
    return path


def deployment_processes(args: argparse.Namespace) -> dict[str, tuple[str, ...]]:
    """The processes of the run, in start order (the recorder first, the plant last), and the nodes each hosts."""
    recording = not args.no_record
    if args.deployment == "processes":
        return {short: PROCESSES[short][2] for short in DEPLOYMENTS["processes"] if recording or short != "recorder"}
    if recording and args.recorder_placement == "composed":
        return {"composed": ("recorder", *PROCESSES["composed"][2])}  # first: it hears every node's declarations
    return {**({"recorder": ("recorder",)} if recording else {}), "composed": PROCESSES["composed"][2]}


def start_processes(processes: dict[str, tuple[str, ...]], params: dict, params_file: pathlib.Path,
                    log_dir: pathlib.Path, netns: dict[str, str] | None = None,
                    cpus: dict[str, set[int]] | None = None,
                    batch: set[str] = frozenset(), namespace: str = "/") -> dict[str, subprocess.Popen]:
    """Start ``processes`` (see :func:`deployment_processes`) in their order.

    ``netns`` maps a process (plant, foc, controller, composed, recorder) to the network namespace it
    runs in, ``cpus`` to the CPUs it may run on (set before the node starts any thread, so all inherit
    it); the processes in ``batch`` run under SCHED_BATCH (see :func:`pinned_cpus`); every node runs in
    ``namespace``.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    procs = {}
    for short, nodes in processes.items():
        package, executable, default_nodes = PROCESSES[short]
        components = list(nodes) if nodes != default_nodes else []  # the composed process with the recorder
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


def bring_up_drive(node, executor, namespace: str, alive: Callable[[], bool], timeout: float = START_TIMEOUT,
                   before_activate: Callable[[], None] | None = None) -> None:
    """run_system as the drive's manager (the nodes start with autostart false): configure the FOC and the plant,
    (``before_activate``, e.g. send the scripted goals), then activate the FOC and, last, the plant's power
    stage. LifecycleError when a node does not come up within ``timeout`` [s] (or a process has died) or
    refuses a transition."""
    from sc_runtime.lifecycle_client import LifecycleClient

    prefix = namespace.rstrip("/")
    clients = [LifecycleClient(node, f"{prefix}/{name}", executor) for name in ("foc_node", "plant_node")]
    for client in clients:
        client.wait(timeout, alive)
    for client in clients:
        client.change("configure")
    if before_activate is not None:
        before_activate()
    for client in clients:
        client.change("activate")


def stop_processes(procs: dict[str, subprocess.Popen], timeout: float = 20.0, wait: bool = True) -> None:
    """SIGINT every process still running, then (``wait``) SIGKILL what has not exited after ``timeout``.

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


def _placement(args: argparse.Namespace) -> tuple[dict[str, str], dict[str, set[int]], set[str]]:
    """(network namespaces, CPU sets, SCHED_BATCH processes) per process of the deployment."""
    composed = args.deployment == "composed"

    def process(short: str) -> str:
        return "composed" if composed and short in CHAIN else short

    netns = {process(node): name for node, name in (parse_netns(text) for text in args.netns)}
    cpus = {process(node): chosen for node, chosen in pinned_cpus(os.sched_getaffinity(0)).items()} \
        if args.pin else {}
    cpus.update((process(node), chosen) for node, chosen in (parse_cpus(text) for text in args.cpus))
    batch = {process(node) for node in CHAIN} if args.pin and args.mode == "lockstep" else set()
    return netns, cpus, batch


def run(args: argparse.Namespace) -> RunResult:
    """Run one scenario; return the reports of every node (BadArgumentError before anything starts)."""
    tables = node_parameter_tables()
    params = node_parameters(args, tables)
    goals = scripted_goals(args, params, tables)
    netns, cpus, batch = _placement(args)
    processes = deployment_processes(args)
    for short in processes:
        executable_path(*PROCESSES[short][:2])

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sc_interfaces.msg import RunReport
    from sc_runtime.lifecycle_client import LifecycleError
    from sc_runtime.process import use_middleware_profile
    from sc_runtime.qos import REPORT_QOS
    from sc_runtime.topics import TOPIC_RUN_REPORT

    use_middleware_profile()  # for run_system's own node and every process it starts

    out = pathlib.Path(args.out)
    if args.overwrite:
        clear_run(out)
    params_file = write_params_file(params, out / "params.yaml", args.namespace)
    result = RunResult()
    interrupted = []
    previous_handlers = {sig: signal.signal(sig, lambda *_: interrupted.append(True))
                         for sig in (signal.SIGINT, signal.SIGTERM)}
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("run_system", namespace=args.namespace, context=context)  # the axis's /run_report
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def on_report(msg: RunReport) -> None:
        result.reports[msg.node] = {
            "status": msg.status,
            "published": dict(zip(msg.topics, msg.published, strict=True)),
            "received": dict(zip(msg.input_topics, msg.received, strict=True)),
            "dropped": dict(zip(msg.input_topics, msg.dropped, strict=True)),
            "faults": list(msg.faults),
            "metrics": dict(zip(msg.metric_names, msg.metric_values, strict=True)),
        }

    node.create_subscription(RunReport, TOPIC_RUN_REPORT, on_report, REPORT_QOS)
    start = time.monotonic()
    procs = start_processes(processes, params, params_file, out / "logs", netns, cpus, batch, args.namespace)
    hosts = processes
    plant_proc = procs["composed" if args.deployment == "composed" else "plant"]
    lost: set[str] = set()  # processes that died during the run (--keep-going carries on without them)
    records: list[dict] = []

    def alive() -> bool:
        return all(p.poll() is None for p in procs.values())

    def send() -> None:
        records.extend(send_goals(node, executor, args.namespace, goals, not args.no_record, alive))

    try:
        try:
            bring_up_drive(node, executor, args.namespace, alive, before_activate=send if goals else None)
        except (LifecycleError, GoalError) as error:
            result.failures.append(f"bringing up the drive: {error}")
            interrupted.append(True)
        while not interrupted:
            executor.spin_once(timeout_sec=0.05)
            if "plant_node" in result.reports or plant_proc.poll() is not None:
                break  # the plant has finished (or died)
            dead = [s for s, p in procs.items() if p is not plant_proc and s not in lost and p.poll() is not None]
            if dead:
                result.failures += [f"{' + '.join(hosts[s])} exited with code {procs[s].returncode} during the run"
                                    for s in dead]
                lost.update(dead)
                if not args.keep_going:
                    break
            if args.timeout and time.monotonic() - start > args.timeout:
                result.failures.append(f"the run did not end within {args.timeout:g} s")
                break
        if interrupted and not result.failures:
            result.failures.append("interrupted (SIGINT/SIGTERM)")
        # The plant finished (or something failed): wait for its report (and the goals' last results), then stop
        # the others.
        _spin_for(executor, lambda: "plant_node" in result.reports or plant_proc.poll() is not None, 5.0)
        _spin_for(executor, lambda: all(r["future"].done() for r in records), 1.0 if records else 0.0)
        result.goals = goal_outcomes(records)
        chain = {s: p for s, p in procs.items() if s != "recorder"}
        stop_processes({s: p for s, p in chain.items() if p is not plant_proc}, wait=False)
        stop_processes(chain)  # (a recorder composed with the nodes takes their reports before it closes)
        _spin_for(executor, lambda: all(n in result.reports for s in chain for n in hosts[s]), 5.0)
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
        for name in hosts[short]:
            result.exit_codes[name] = proc.returncode
            report = result.reports.get(name)
            if report is None:
                if short in lost:  # its death is a failure already: add what it said last
                    result.failures.append(f"{name}: {_last_line(out, short)}")
                else:
                    result.failures.append(f"{name} sent no report (exit code {proc.returncode}): "
                                           f"{_last_line(out, short)}")
            elif report["status"] != "ok":
                result.failures.append(report["status"])
            elif proc.returncode not in (0, None) and short not in lost:
                result.failures.append(f"{name} exited with code {proc.returncode}")
    (out / "run.json").write_text(json.dumps(
        {"args": vars(args), "parameters": params, "reports": result.reports, "exit_codes": result.exit_codes,
         "failures": result.failures, "trips": result.trips, "wall_time": result.wall_time,
         "goals": result.goals}, indent=2, default=str))
    return result


def _last_line(out: pathlib.Path, short: str) -> str:
    """What a process logged last (its reason, when it ended at start), without a traceback's frames."""
    lines = (out / "logs" / f"{short}.log").read_text(errors="replace").strip().splitlines()
    return lines[-1].strip() if lines else "(no output)"


def _spin_for(executor, done, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def summary(args: argparse.Namespace, result: RunResult) -> str:
    """The one-screen summary of a run."""
    plant = result.reports.get("plant_node", {}).get("metrics", {})
    ctrl = result.reports.get("position_controller_node", {}).get("metrics", {})
    lines = [f"run: {args.controller} controller, case {args.case}, {args.mode}, {args.deployment}, "
             f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"]
    if "final_slider_position" in ctrl:
        lines.append(f"  final slider position  {ctrl['final_slider_position']:.5f} m "
                     f"(error {ctrl['final_error'] * 1e3:+.3f} mm)")
        lines.append(f"  final S                {ctrl['final_sliding_surface']:+.4f} 1/s")
        lines.append(f"  peak |iq*|             {ctrl['peak_iq_ref']:.3f} A")
    if "simulated_time" in plant:
        lines.append(f"  simulated / wall time  {plant['simulated_time']:.3f} s / {plant['wall_time']:.2f} s "
                     f"(real-time factor {plant['real_time_factor']:.2f}; whole run {result.wall_time:.1f} s)")
        if "missed_deadlines" in plant:
            steps = max(plant["steps"], 1.0)
            missed, stalls = plant["missed_deadlines"], plant["missed_deadlines_in_stalls"]
            lines.append(f"  real time: rate {plant['achieved_rate']:.0f} Hz, missed deadlines "
                         f"{100 * missed / steps:.1f} % ({stalls:.0f} of {missed:.0f} after stalls of the process), "
                         f"commands late "
                         f"{100 * plant['commands_late'] / steps:.1f} %, latency p50 "
                         f"{plant.get('latency_p50', 0) * 1e6:.0f} us, p99 {plant.get('latency_p99', 0) * 1e6:.0f} us")
    for number, outcome in enumerate(result.goals, 1):
        g = outcome["goal"]
        what = f"{g['profile'] or 'point_to_point'} to {g['target_position']:.4f} m at {g['start_time']:g} s"
        line = f"  goal {number}  {what}: {outcome['status']}, {outcome['message']}"
        if "rms_tracking_error" in outcome and not outcome["message"].startswith("refused"):
            line += (f" (tracking RMS {outcome['rms_tracking_error'] * 1e3:.3f} mm, max "
                     f"{outcome['max_tracking_error'] * 1e3:.3f} mm, peak |iq*| {outcome['peak_current']:.2f} A)")
        lines.append(line)
    dropped = {f"{n}:{t}": c for n, r in result.reports.items() for t, c in r["dropped"].items() if c}
    if dropped:
        lines.append(f"  dropped messages       {dropped}")
    if result.failures:
        verdict = "FAILED: " + "; ".join(result.failures)
    elif result.trips:
        verdict = "TRIPPED: " + "; ".join(result.trips)
    else:
        verdict = "ok"
    lines.append("  result                 " + verdict)
    if result.failures and result.trips:
        lines.append("  trips                  " + "; ".join(result.trips))
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The command line of run_system.py (a bad one: one line, exit code 2)."""
    from sc_runtime.cli import OneLineParser

    parser = OneLineParser(prog="run_system", description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", choices=("robust", "adaptive"), default="adaptive")
    parser.add_argument("--case", choices=("nominal", "load", "load_disturbance"), default="nominal")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds (default 3.0)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--deployment", choices=tuple(DEPLOYMENTS), default="processes",
                        help="processes: one process per node; composed: plant, FOC and controller in one")
    parser.add_argument("--out", default="runs/latest",
                        help="run directory: the bag (metadata.yaml + .mcap), logs/, params.yaml and run.json")
    parser.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    parser.add_argument("--no-record", action="store_true", help="do not record the run")
    parser.add_argument("--recorder-placement", choices=("own", "composed"), default="composed",
                        help="composed deployment: the recorder in its own process or in the nodes' process "
                             "(one process per node: its own)")
    parser.add_argument("--compression", choices=("none", "lz4", "zstd"), default="zstd",
                        help="MCAP chunk compression of the recording")
    parser.add_argument("--param", action="append", default=[], metavar="NODE.NAME=VALUE",
                        help="node parameter (NODE: plant, foc or controller); repeatable")
    parser.add_argument("--keep-going", action="store_true",
                        help="carry on when a node other than the plant dies (it may be restarted by hand)")
    parser.add_argument("--netns", action="append", default=[], metavar="NODE=NAMESPACE",
                        help="run NODE (plant, foc, controller, composed, recorder) in a network namespace "
                             "(see run_multihost.sh); repeatable")
    parser.add_argument("--cpus", action="append", default=[], metavar="NODE=CPU[,CPU...]",
                        help="run NODE (plant, foc, controller, composed, recorder) on these CPUs only; repeatable")
    parser.add_argument("--pin", action="store_true",
                        help="plant, FOC and controller on one CPU, the recorder on the others (--cpus overrides)")
    parser.add_argument("--timeout", type=float, default=0.0, help="wall-clock limit of the whole run [s], 0 = none")
    parser.add_argument("--goals", metavar="FILE.yaml",
                        help="scripted MoveSlider goals (a list: time [s], then the goal's fields; example: "
                             "share/sc_controller/config/goals_example.yaml); the slider holds at its initial "
                             "position until the first (no file: the paper's step)")
    parser.add_argument("--namespace", default="/",
                        help="the axis's namespace (e.g. /axis1): every node, topic and the bag move into it, "
                             "so that several axes run side by side in one domain")
    return parser


NAMESPACE = re.compile(r"/|(/[A-Za-z_][A-Za-z0-9_]*)+")
RUN_FILES = ("metadata.yaml", "run.json", "params.yaml")  # what a run leaves in --out (and its .mcap, logs/)


def check_arguments(args: argparse.Namespace) -> None:
    """What argparse cannot check, before anything starts or is written (BadArgumentError)."""
    if not (args.duration > 0 and math.isfinite(args.duration)):
        raise BadArgumentError(f"--duration must be a finite number > 0, got {args.duration}")
    if not (args.timeout >= 0 and math.isfinite(args.timeout)):
        raise BadArgumentError(f"--timeout must be a finite number >= 0, got {args.timeout}")
    if not NAMESPACE.fullmatch(args.namespace):
        raise BadArgumentError(f"--namespace {args.namespace!r} is not a ROS namespace (/name[/name...], "
                               "letters, digits and _, not starting with a digit)")
    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadArgumentError(f"--out {out} is a file, not a directory")
    old = [p.name for p in (*(out / f for f in RUN_FILES), *out.glob("*.mcap")) if p.exists()] if out.is_dir() else []
    if old and not args.overwrite:
        raise BadArgumentError(f"--out {out} holds a run already ({', '.join(sorted(old))}): another --out, or "
                               f"--overwrite")


def clear_run(out: pathlib.Path) -> None:
    """--overwrite: remove what an earlier run left in ``out`` (its bag, logs, params and report)."""
    import shutil

    for path in (*(out / f for f in RUN_FILES), *out.glob("*.mcap"), out / "metadata.yaml.tmp"):
        path.unlink(missing_ok=True)
    shutil.rmtree(out / "logs", ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        check_arguments(args)
        result = run(args)
    except BadArgumentError as error:
        print(f"run_system: {error}", file=sys.stderr)
        return EXIT_BAD_ARGUMENT
    print(summary(args, result))
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main())
