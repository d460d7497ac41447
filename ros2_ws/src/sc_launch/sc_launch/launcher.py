"""One run: everything checked (nothing started on a bad value), the processes started, the drive brought
up, the goals sent, the run watched until the plant has simulated its duration (or something failed),
every process stopped, and the result recorded in OUT/run.json."""

from __future__ import annotations

import dataclasses
import pathlib
import signal
import subprocess
import time

from sc_launch.deployment import PROCESSES, deployment_processes, placement, plant_process
from sc_launch.goals import GoalError, goal_outcomes, scripted_goals, send_goals
from sc_launch.lifecycle import bring_up_drive
from sc_launch.names import node_parameter_tables
from sc_launch.options import RunOptions, check_options, clear_run
from sc_launch.parameters import node_parameters, write_params_file
from sc_launch.processes import executable_path, last_line, start_processes, stop_processes
from sc_launch.result import RunResult, write_run_json
from sc_launch.spin import spin_for
from sc_launch.topology import goal_listeners, listeners, participants


def run(options: RunOptions | None = None, /, **overrides) -> RunResult:
    """Run one scenario (``options``, or RunOptions' fields as keywords, e.g. ``run(controller="robust",
    case="load", duration=1.0, out="runs/x", extra_listeners={"/joint_states": 1})``) and return its result;
    OUT/run.json records it. BadArgumentError (one line) before anything starts or is written for a value
    that cannot be used."""
    options = RunOptions(**overrides) if options is None else dataclasses.replace(options, **overrides)
    check_options(options)
    tables = node_parameter_tables()
    params = node_parameters(options, tables)
    goals = scripted_goals(options, params, tables)
    netns, cpus, batch = placement(options)
    processes = deployment_processes(options)
    for short in processes:
        executable_path(*PROCESSES[short][:2])
    goal_topics = goal_listeners(participants(options.recording, bool(goals)),
                                 listeners(options.extra_listeners, options.namespace))

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sc_interfaces.msg import RunReport
    from sc_runtime.lifecycle_client import LifecycleError
    from sc_runtime.process import use_middleware_profile
    from sc_runtime.qos import REPORT_QOS
    from sc_runtime.topics import TOPIC_RUN_REPORT

    use_middleware_profile()  # for the launcher's own node and every process it starts

    out = pathlib.Path(options.out)
    if options.overwrite:
        clear_run(out)
    params_file = write_params_file(params, out / "params.yaml", options.namespace)
    result = RunResult(controller=str(params["controller"]["mode"]))
    interrupted = []
    previous_handlers = {sig: signal.signal(sig, lambda *_: interrupted.append(True))
                         for sig in (signal.SIGINT, signal.SIGTERM)}
    start = time.monotonic()

    def phase(name: str) -> None:
        result.phases[name] = time.monotonic() - start

    # The processes first: their start-up (imports, the compiled kernels' loading) goes on while the launcher makes
    # its own node, which hears every report all the same (transient local: sc_runtime.qos.REPORT_QOS).
    procs = start_processes(processes, params, params_file, out / "logs", netns, cpus, batch, options.namespace)
    phase("processes started")
    context = rclpy.Context()
    try:
        rclpy.init(context=context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        node = rclpy.create_node("run_system", namespace=options.namespace, context=context,  # the axis's /run_report
                                 start_parameter_services=False)  # (nothing to set: its options are its command line)
    except BaseException:
        stop_processes(procs, timeout=2.0)  # nothing left running
        raise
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
    plant_proc = procs[plant_process(options.deployment)]
    lost: set[str] = set()  # processes that died during the run (--keep-going carries on without them)
    records: list[dict] = []

    def alive() -> bool:
        return all(p.poll() is None for p in procs.values())

    def send() -> None:
        records.extend(send_goals(node, executor, options.namespace, goals, goal_topics, alive))

    try:
        if options.goals:  # the goals reach the controller before the drive is enabled (else it autostarts)
            try:
                bring_up_drive(node, executor, options.namespace, alive, before_activate=send, phase=phase)
            except (LifecycleError, GoalError) as error:
                result.failures.append(f"bringing up the drive: {error}")
                interrupted.append(True)
        while not interrupted:
            executor.spin_once(timeout_sec=0.05)
            if "plant_node" in result.reports or plant_proc.poll() is not None:
                break  # the plant has finished (or died)
            dead = [s for s, p in procs.items() if p is not plant_proc and s not in lost and p.poll() is not None]
            if dead:
                result.failures += [f"{' + '.join(processes[s])} exited with code {procs[s].returncode} during "
                                    "the run" for s in dead]
                lost.update(dead)
                if not options.keep_going:
                    break
            if options.timeout and time.monotonic() - start > options.timeout:
                result.failures.append(f"the run did not end within {options.timeout:g} s")
                break
        phase("plant finished")
        if interrupted and not result.failures:
            result.failures.append("interrupted (SIGINT/SIGTERM)")
        # The plant finished (or something failed): wait for its report (and the goals' last results), then stop
        # the others.
        spin_for(executor, lambda: "plant_node" in result.reports or plant_proc.poll() is not None, 5.0)
        spin_for(executor, lambda: all(r["future"].done() for r in records), 1.0 if records else 0.0)
        result.goals = goal_outcomes(records)
        chain = {s: p for s, p in procs.items() if s != "recorder"}
        stop_processes({s: p for s, p in chain.items() if p is not plant_proc}, wait=False)
        stop_processes(chain)  # (a recorder composed with the nodes takes their reports before it closes)
        spin_for(executor, lambda: all(n in result.reports for s in chain for n in processes[s]), 5.0)
        if "recorder" in procs:  # last, so that it has everything the nodes sent, their reports included
            stop_processes({"recorder": procs["recorder"]}, timeout=30.0)
            spin_for(executor, lambda: "recorder" in result.reports, 5.0)
    finally:
        stop_processes(procs, timeout=2.0)
        for sig, handler in previous_handlers.items():
            signal.signal(sig, handler)
        node.destroy_node()
        rclpy.shutdown(context=context)
    phase("every process stopped")
    result.wall_time = time.monotonic() - start
    account(result, procs, processes, lost, out / "logs")
    if not options.lockstep and not result.failures:
        from sc_launch.twin import lockstep_twin

        result.twin = lockstep_twin(options, params)
        phase("the lock-step twin")
    write_run_json(out / "run.json", options, params, result)
    return result


def account(result: RunResult, procs: dict[str, subprocess.Popen], processes: dict[str, tuple[str, ...]],
            lost: set[str], log_dir: pathlib.Path) -> None:
    """Each node's exit code into ``result``, and a failure for each node that sent no report, reported a
    failure or exited with an error (those ``lost`` during the run have theirs already: what they said last)."""
    for short, proc in procs.items():
        for name in processes[short]:
            result.exit_codes[name] = proc.returncode
            report = result.reports.get(name)
            if report is None:
                if short in lost:  # its death is a failure already: add what it said last
                    result.failures.append(f"{name}: {last_line(log_dir, short)}")
                else:
                    result.failures.append(f"{name} sent no report (exit code {proc.returncode}): "
                                           f"{last_line(log_dir, short)}")
            elif report["status"] != "ok":
                result.failures.append(report["status"])
            elif proc.returncode not in (0, None) and short not in lost:
                result.failures.append(f"{name} exited with code {proc.returncode}")
