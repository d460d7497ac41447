#!/usr/bin/env python3
"""make bench: the speed of every deployment, measured side by side in one run, and its targets judged.

Per trial (trials interleaved, so the machine's noise hits every row alike): how often the machine
stalls a sleeping process (its noise, measured, not assumed); the round-trip floor between two
processes (free and on one CPU); the compiled reference loop; lock-step runs at 5 kHz / 1 kHz with
the recorder — composed (without the recorder too, and with a passive observer process), processes
(free and --pin), the drive (free and --pin) —, the whole wall time of a 1 s composed run, and 10 s
real-time runs with the drive's default parameters, composed, processes and drive (and the drive on two
hosts), against the composed lock-step run. Each process's CPU time per 200 us step comes from the run
reports, and in real time the part of it the loop spent polling toward its deadlines. Then the analysis speed.
Reports medians and [min, max] over the trials, writes runs/bench/bench.json and bench.txt, and
judges the targets of the composition issue on the medians: the exit status is 1 while one is not met.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import statistics
import subprocess
import sys
import time

from sc_launch.result import cpu_per_period

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "bench"
RUN_SYSTEM = ROOT / "launch_scripts" / "run_system.py"
CHAIN = ("plant_node", "foc_node", "position_controller_node")


def floor(n: int, pinned: bool = False) -> dict[str, float]:
    """Round trip DriveState -> PwmCommand between two processes [s]; ``pinned``: both on one CPU."""
    cpu = {min(os.sched_getaffinity(0))}

    def start(*args: str, **kwargs) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "pingpong.py"), *args], **kwargs)
        if pinned:
            os.sched_setaffinity(proc.pid, cpu)  # before its middleware starts a thread
        return proc

    echo = start("echo", "120", stdout=subprocess.DEVNULL)
    try:
        ping = start("ping", str(n), stdout=subprocess.PIPE, text=True)
        out, _ = ping.communicate(timeout=120)
        if ping.returncode != 0:
            raise RuntimeError(f"pingpong ping exited with {ping.returncode}")
    finally:
        echo.kill()
        echo.wait()
    samples = sorted(json.loads(out.strip().splitlines()[-1]))
    return {"p50": samples[len(samples) // 2], "p99": samples[int(0.99 * len(samples))]}


def machine_stalls(duration: float = 3.0, sleep: float = 0.005, late: float = 0.010) -> dict[str, float]:
    """How often this machine stops a process that asked for a ``sleep`` [s]: sleeps late by > ``late`` [s].

    On a shared virtual machine every process can be held up now and then for tens of ms, idle or not;
    such a stall hits every node at once, so it shows in every row's tail.
    """
    overshoots = []
    end = time.monotonic() + duration
    while time.monotonic() < end:
        start = time.perf_counter()
        time.sleep(sleep)
        overshoot = time.perf_counter() - start - sleep
        if overshoot > late:
            overshoots.append(overshoot)
    return {"per_second": len(overshoots) / duration, "max": max(overshoots, default=0.0),
            "lost_fraction": sum(overshoots) / duration}


def reference(duration: float) -> dict[str, float]:
    from sc_system.reference_loop import make_setup, run_reference

    setup = make_setup("adaptive", "nominal")
    run_reference(setup, 0.01)  # the compiled kernels loaded
    start = time.perf_counter()
    run_reference(setup, duration)
    return {"real_time_factor": duration / (time.perf_counter() - start)}


STUDY_SPEC = """duration: 3.0
axes:
  controller.mode: [robust, adaptive]
  plant.load_mass: {from: 0.0, to: 5.0, count: 50}
  plant.external_force: {from: -10.0, to: 10.0, count: 10}
"""  # 1000 scenarios of 3 s


def study_speed() -> dict[str, float]:
    """The studies' batch engine against the sequential reference loop: scenarios of 3 s per second, each, and
    the whole study of 1000 scenarios (setups, batch, metrics) [s]."""
    import tempfile

    from sc_study.spec import load_study
    from sc_study.study import run_study
    from sc_system.reference_loop import make_setup, run_reference

    setup = make_setup("adaptive", "load")
    run_reference(setup, 0.01)
    start = time.perf_counter()
    run_reference(setup, 3.0)
    sequential = 1.0 / (time.perf_counter() - start)
    with tempfile.NamedTemporaryFile("w", suffix=".yaml") as spec:
        spec.write(STUDY_SPEC)
        spec.flush()
        study = load_study(spec.name)
    run_study(study._replace(scenarios=study.scenarios[:2], duration=0.01))  # compiled code loaded
    start = time.perf_counter()
    rows = run_study(study)
    whole = time.perf_counter() - start
    return {"sequential_per_second": sequential, "batch_per_second": len(rows) / whole, "whole_1000": whole,
            "scenarios": len(rows), **engine_speed(setup)}


TUNE_SPEC = """mode: cascade
gains:
  controller.cascade_kp: {low: 1.0, high: 40.0, log: true}
  controller.cascade_kv: {low: 0.2, high: 10.0, log: true}
  controller.cascade_ki: {low: 0.1, high: 200.0, log: true}
scenarios:
  duration: 3.0
  axes:
    plant.load_mass: {from: 0.0, to: 5.0, count: 10}
    plant.external_force: {from: -10.0, to: 10.0, count: 5}
objective: {metric: final_error, aggregate: max}
constraints: {tripped: false, diverged: false, peak_iq_ref: {max: 7.9}}
search: {generations: 20, population: 16, seed: 1}
"""  # 20 generations x 16 candidates x 50 scenarios of 3 s


def tuning_speed() -> dict[str, float]:
    """study.py --tune's search (sc_study.tune.search) on TUNE_SPEC, in this process: its wall time [s]."""
    import tempfile

    from sc_study.study import METRICS
    from sc_study.tune import search
    from sc_study.tune_spec import load_tunings

    with tempfile.NamedTemporaryFile("w", suffix=".yaml") as spec:
        spec.write(TUNE_SPEC)
        spec.flush()
        tuning = load_tunings(spec.name, METRICS[:-2])[0]
    start = time.perf_counter()
    _, best, history = search(tuning)
    scenarios = sum(h["candidates"] for h in history) * len(tuning.study.scenarios)
    return {"whole": time.perf_counter() - start, "scenarios": scenarios, "objective": best.objective}


def engine_speed(setup) -> dict[str, float]:
    """The compiled batch loop alone (no setup, no metrics): 64 scenarios of 3 s on one thread and on every
    thread, [ms] per scenario."""
    import numba
    from sc_study.batch import simulate

    out = {}
    threads = numba.get_num_threads()
    for name, count in (("engine_one_thread_ms", 1), ("engine_all_threads_ms", threads)):
        numba.set_num_threads(count)
        start = time.perf_counter()
        simulate([setup] * 64, 3.0)
        out[name] = (time.perf_counter() - start) / 64 * 1e3
    numba.set_num_threads(threads)
    return out


def run(name: str, duration: float, *extra: str, observer: bool = False, hosts: bool = False) -> dict:
    """One run_system run (``hosts``: through run_multihost.sh, each process on its network-namespace host); its
    plant metrics, CPU per step by process, losses, trips, whole wall time."""
    out = OUT / name
    watcher = None
    if observer:
        watcher = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "observer.py"), "120"],
                                   stdout=subprocess.PIPE, text=True)
        time.sleep(1.0)  # up and discovering before the run starts
    start = time.monotonic()
    launcher = ["bash", str(MULTIHOST)] if hosts else [sys.executable, str(RUN_SYSTEM)]
    result = subprocess.run([*launcher, "--duration", str(duration), "--out", str(out), "--overwrite", *extra],
                            capture_output=True, text=True, timeout=600)
    whole = time.monotonic() - start
    if watcher is not None:
        watcher.terminate()
        watcher.wait()
    report = json.loads((out / "run.json").read_text())
    if result.returncode not in (0, 3, 4):  # 3: the drive tripped, 4: not real time (rows of their own)
        raise RuntimeError(f"{name}: {result.stdout}{result.stderr}")
    reports = report["reports"]
    plant = reports["plant_node"]["metrics"]
    cpu: dict[str, float] = {}  # process -> CPU s per step (a composed process reports once per node)
    for rep in reports.values():
        metrics = rep["metrics"]
        if "cpu_time" in metrics:
            key = "+".join(n for n, r in reports.items() if r["metrics"].get("pid") == metrics.get("pid"))
            cpu[key] = metrics["cpu_time"] / plant["steps"]
        if metrics.get("writer_cpu_time"):
            cpu["bag writer"] = metrics["writer_cpu_time"] / plant["steps"]
    lost = 0
    if "recorder" in reports:
        recorded = reports["recorder"]["received"]
        lost = sum(n - recorded.get(topic, 0) for node in CHAIN for topic, n in reports[node]["published"].items())
    foc = reports.get("foc_node", {}).get("metrics", {})
    link = {q: foc.get(f"controller_link_{q}", math.nan) for q in ("p50", "p99", "max")}  # real time: the FOC's
    return {**plant, "final_error": reports["position_controller_node"]["metrics"]["final_error"],
            "controller_link": link,
            "lost": lost, "cpu_per_step": cpu, "cpu_per_period": cpu_per_period(plant) or {},
            "trips": len(report.get("trips", [])), "whole": whole, "out": str(out),
            "not_real_time": float(result.returncode == 4)}


def analysis_speed(bag: str) -> dict[str, float]:
    """Read and decode every message of one bag: sc_bag's reader vs rosbags' AnyReader [s]."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from sc_bag.bag_reader import Bag

    start = time.perf_counter()
    n_ours = sum(1 for _ in Bag(bag).decoded())
    ours = time.perf_counter() - start
    start = time.perf_counter()
    with AnyReader([pathlib.Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        n_theirs = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)
    theirs = time.perf_counter() - start
    assert n_ours == n_theirs
    return {"messages": n_ours, "sc_bag_s": ours, "rosbags_s": theirs}


def stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


RUNS = {  # row key -> (label, duration key, run_system arguments, with an observer)
    "composed": ("composed lock-step + recorder", "lockstep", ("--deployment", "composed"), False),
    "composed_norec": ("composed lock-step, no recorder", "lockstep", ("--deployment", "composed", "--no-record"),
                       False),
    "composed_observed": ("composed lock-step + recorder + observer", "lockstep", ("--deployment", "composed"), True),
    "composed_1s": ("composed lock-step + recorder, 1 s", "one", ("--deployment", "composed"), False),
    "processes": ("processes lock-step + recorder", "lockstep", ("--deployment", "processes"), False),
    "processes_pin": ("processes --pin lock-step + recorder", "lockstep", ("--deployment", "processes", "--pin"),
                      False),
    "drive": ("drive lock-step + recorder", "lockstep", ("--deployment", "drive"), False),
    # the drive's process and the controller's on one CPU (they take turns in lock-step), the bag writer on the other
    "drive_pin": ("drive --pin lock-step + recorder", "lockstep", ("--deployment", "drive", "--pin"), False),
    "composed_10s": ("composed lock-step + recorder, 10 s", "realtime", ("--deployment", "composed"), False),
    "rt_composed": ("real time composed", "realtime", ("--deployment", "composed", "--mode", "realtime"), False),
    "rt_processes": ("real time processes", "realtime", ("--deployment", "processes", "--mode", "realtime"), False),
    "rt_drive": ("real time drive", "realtime", ("--deployment", "drive", "--mode", "realtime"), False),
    # The drive and the controller on two network-namespace hosts (launch_scripts/run_multihost.sh; needs root).
    "rt_drive_hosts": ("real time drive, two hosts", "realtime", ("--deployment", "drive", "--mode", "realtime"),
                       False),
}
MULTIHOST = ROOT / "launch_scripts" / "run_multihost.sh"
ON_HOSTS = {"rt_drive_hosts"}  # the rows run through MULTIHOST


PERIOD_ROWS = (("cpu", "CPU per period, the plant's process"), ("polling", "of it polling toward the deadline"),
               ("work", "the period's work (CPU - polling)"),
               ("middleware_threads", "of the work, the middleware's threads (CPU - the loop's thread)"))


def table_of(rows: dict[str, list]) -> dict[str, dict[str, float]]:
    table = {
        "machine: 5 ms sleeps late by > 10 ms, per second": stats([r["per_second"] for r in rows["stalls"]]),
        "machine: the longest of them [ms]": stats([r["max"] * 1e3 for r in rows["stalls"]]),
        "machine: time lost to them [%]": stats([100 * r["lost_fraction"] for r in rows["stalls"]]),
        "floor round trip p50 [us]": stats([r["p50"] * 1e6 for r in rows["floor"]]),
        "floor round trip p99 [us]": stats([r["p99"] * 1e6 for r in rows["floor"]]),
        "floor, both on one CPU: round trip p50 [us]": stats([r["p50"] * 1e6 for r in rows["floor_pinned"]]),
        "reference loop (compiled, no ROS) real-time factor": stats([r["real_time_factor"] for r in rows["reference"]]),
        "study: sequential reference loop, 3 s scenarios per second": stats(
            [r["sequential_per_second"] for r in rows["study"]]),
        "study: batch engine, 3 s scenarios per second": stats([r["batch_per_second"] for r in rows["study"]]),
        "study: batch / sequential reference loop [x]": stats(
            [r["batch_per_second"] / r["sequential_per_second"] for r in rows["study"]]),
        "study: 1000 scenarios of 3 s, whole [s]": stats([r["whole_1000"] for r in rows["study"]]),
        "study: batch loop alone, one thread [ms per 3 s scenario]": stats(
            [r["engine_one_thread_ms"] for r in rows["study"]]),
        "study: batch loop alone, every thread [ms per 3 s scenario]": stats(
            [r["engine_all_threads_ms"] for r in rows["study"]]),
    }
    for key in ("composed", "composed_norec", "composed_observed", "processes", "processes_pin", "drive",
                "drive_pin"):
        label, r = RUNS[key][0], rows[key]
        table[f"{label}: real-time factor"] = stats([x["real_time_factor"] for x in r])
        # The same speed as a share of the reference loop's of the same trial: what compares across machines.
        table[f"{label}: speed / the reference loop's"] = stats(
            [x["real_time_factor"] / ref["real_time_factor"] for x, ref in zip(r, rows["reference"], strict=True)])
        table[f"{label}: step (plant->FOC->plant) p50 [us]"] = stats([x["exchange_p50"] * 1e6 for x in r])
        table[f"{label}: position tick (+ controller) p50 [us]"] = stats(
            [x["exchange_position_tick_p50"] * 1e6 for x in r])
        for process in sorted({p for x in r for p in x["cpu_per_step"]}):
            values = [x["cpu_per_step"][process] * 1e6 for x in r if process in x["cpu_per_step"]]
            table[f"{label}: CPU per step, {process} [us]"] = stats(values)
    table["composed: recorder's cost (RTF without / with)"] = stats(
        [a["real_time_factor"] / b["real_time_factor"] for a, b in zip(rows["composed_norec"], rows["composed"],
                                                                      strict=True)])
    table["composed: a passive observer's cost [% of the speed]"] = stats(
        [100 * (1 - b["real_time_factor"] / a["real_time_factor"])
         for a, b in zip(rows["composed"], rows["composed_observed"], strict=True)])
    table["composed / processes --pin speed (RTF ratio)"] = stats(
        [a["real_time_factor"] / b["real_time_factor"] for a, b in zip(rows["composed"], rows["processes_pin"],
                                                                      strict=True)])
    table["composed 1 s lock-step run, whole wall time (start and stop) [s]"] = stats(
        [x["whole"] for x in rows["composed_1s"]])
    for key in ("composed", "processes", "processes_pin", "composed_10s"):
        table[f"messages lost, {RUNS[key][0]}"] = stats([float(x["lost"]) for x in rows[key]])
    for key in ("rt_composed", "rt_processes", "rt_drive", "rt_drive_hosts"):
        label, r = RUNS[key][0], rows[key]
        if not r:  # not run (the hosts' row without root)
            continue
        table[f"{label}: achieved rate [% of 5 kHz]"] = stats([100 * x["achieved_rate"] / 5000.0 for x in r])
        table[f"{label}: command latency p50 [us]"] = stats([x.get("latency_p50", math.nan) * 1e6 for x in r])
        table[f"{label}: command latency p99 [us]"] = stats([x.get("latency_p99", math.nan) * 1e6 for x in r])
        table[f"{label}: command latency max [us]"] = stats([x.get("latency_max", math.nan) * 1e6 for x in r])
        for q in ("p50", "p99", "max"):  # a position sample at the FOC to its command's receipt, the drive's clock
            table[f"{label}: controller link {q} [us]"] = stats([x["controller_link"][q] * 1e6 for x in r])
        table[f"{label}: missed deadlines [% of steps]"] = stats([100 * x["missed_deadlines"] / x["steps"] for x in r])
        table[f"{label}: of them after stalls of the process [%]"] = stats(
            [100 * x["missed_deadlines_in_stalls"] / max(x["missed_deadlines"], 1.0) for x in r])
        table[f"{label}: commands late (not the step's own) [% of steps]"] = stats(
            [100 * x["commands_late"] / x["steps"] for x in r])
        # The CPU of the plant's process per 200 us period and its parts (sc_launch.result.cpu_per_period): the loop's
        # polling toward the next deadline (SPIN_MARGIN before each; sc_runtime.executor), the rest the period's work.
        for part, row in PERIOD_ROWS:
            table[f"{label}: {row} [us]"] = stats([x["cpu_per_period"].get(part, math.nan) * 1e6 for x in r])
        table[f"{label}: trips and watchdogs (0 = none)"] = stats([float(x["trips"]) for x in r])
        table[f"{label}: not real time (exit 4; 0 = held, 1 = not)"] = stats([x["not_real_time"] for x in r])
        table[f"{label}: behind its clock at the end [ms]"] = stats([x.get("final_lateness", math.nan) * 1e3
                                                                    for x in r])
        table[f"{label} - lock-step: final error [mm]"] = stats(
            [(a["final_error"] - b["final_error"]) * 1e3 for a, b in zip(r, rows["composed_10s"], strict=True)])
    return table


def targets(table: dict[str, dict[str, float]]) -> list[tuple[str, bool]]:
    """The composition issue's targets, judged on the medians of ``table``: (target, met)."""
    def m(key: str) -> float:
        return table[key]["median"]

    rtf = m("composed lock-step + recorder: real-time factor")
    pinned = m("processes --pin lock-step + recorder: real-time factor")
    whole = m("composed 1 s lock-step run, whole wall time (start and stop) [s]")
    observer = m("composed: a passive observer's cost [% of the speed]")
    lost = max(table[k]["max"] for k in table if k.startswith("messages lost"))
    rate, p99 = m("real time composed: achieved rate [% of 5 kHz]"), m("real time composed: command latency p99 [us]")
    trips, error = m("real time composed: trips and watchdogs (0 = none)"), m("real time composed - lock-step: final "
                                                                                 "error [mm]")
    processes_trips = m("real time processes: trips and watchdogs (0 = none)")
    batch, study = m("study: batch / sequential reference loop [x]"), m("study: 1000 scenarios of 3 s, whole [s]")
    tuning = next(v["median"] for k, v in table.items() if k.startswith("tuning: "))
    composed_share = m("composed lock-step + recorder: speed / the reference loop's")
    drive_share = m("drive lock-step + recorder: speed / the reference loop's")
    drive_pinned = m("drive --pin lock-step + recorder: speed / the reference loop's")
    return [
        (f"tuning: 20 x 16 candidates x 50 scenarios of 3 s in <= 600 s: {tuning:.0f} s", tuning <= 600.0),
        (f"composed lock-step + recorder >= 0.35 of the reference loop's speed: {composed_share:.3f}",
         composed_share >= 0.35),
        (f"drive lock-step + recorder >= 0.25 of the reference loop's speed: {drive_share:.3f} "
         f"(--pin: {drive_pinned:.3f})", max(drive_share, drive_pinned) >= 0.25),
        (f"studies: the batch engine >= 50x the sequential reference loop's scenarios per second: {batch:.1f}x",
         batch >= 50.0),
        (f"studies: 1000 scenarios of 3 s in <= 60 s: {study:.1f} s", study <= 60.0),
        (f"composed lock-step + recorder: real-time factor >= 2.0 (stretch 4.0): {rtf:.2f}", rtf >= 2.0),
        (f"processes --pin lock-step + recorder: real-time factor >= 0.8 (stretch 1.0): {pinned:.2f}", pinned >= 0.8),
        (f"1 s composed lock-step run, start and stop included: <= 3 s: {whole:.2f} s", whole <= 3.0),
        (f"a passive observer costs the composed run <= 15 % of its speed: {observer:.1f} %", observer <= 15.0),
        (f"zero messages lost with the recorder (most in a trial: {lost:g})", lost == 0),
        (f"real time composed, default drive: no trip ({trips:g}), >= 99 % of 5 kHz ({rate:.2f} %), "
         f"p99 latency < 200 us ({p99:.0f} us), within 1 mm of lock-step ({error:+.3f} mm)",
         trips == 0 and rate >= 99.0 and p99 < 200.0 and abs(error) <= 1.0),
        (f"real time processes, default drive: no trip ({processes_trips:g})", processes_trips == 0),
        *realtime_targets(table),
    ]


def realtime_targets(table: dict[str, dict[str, float]]) -> list[tuple[str, bool]]:
    """The headroom issue's real-time targets, composed and drive (and the drive on two hosts, where run): no trip,
    >= 99.9 % of the periods on time, and in the drive's process the command latency p99 < 100 us."""
    verdicts = []
    for label in ("real time composed", "real time drive", "real time drive, two hosts"):
        if f"{label}: missed deadlines [% of steps]" not in table:
            continue
        on_time = 100.0 - table[f"{label}: missed deadlines [% of steps]"]["median"]
        trips = table[f"{label}: trips and watchdogs (0 = none)"]["median"]
        p99 = table[f"{label}: command latency p99 [us]"]["median"]
        work = table[f"{label}: the period's work (CPU - polling) [us]"]["median"]
        verdicts.append((f"{label}: no trip ({trips:g}), >= 99.9 % of the periods on time ({on_time:.2f} %), "
                         f"command latency p99 < 100 us ({p99:.0f} us)",
                         trips == 0 and on_time >= 99.9 and p99 < 100.0))
        verdicts.append((f"{label}: the plant's process works at most half of each period, polling apart "
                         f"({work:.0f} of 200 us)", work <= 100.0))
    return verdicts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--duration", type=float, default=3.0, help="lock-step runs [s]")
    parser.add_argument("--realtime-duration", type=float, default=10.0, help="real-time runs [s]")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    OUT.mkdir(parents=True, exist_ok=True)
    durations = {"lockstep": args.duration, "one": 1.0, "realtime": args.realtime_duration}
    rows: dict[str, list] = {k: [] for k in ("stalls", "floor", "floor_pinned", "reference", "study", *RUNS)}
    for trial in range(args.trials):
        print(f"trial {trial + 1}/{args.trials} ...", flush=True)
        rows["stalls"].append(machine_stalls())
        rows["floor"].append(floor(3000))
        rows["floor_pinned"].append(floor(3000, pinned=True))
        rows["reference"].append(reference(2.0))
        rows["study"].append(study_speed())
        for key, (_, duration, extra, observer) in RUNS.items():
            if key in ON_HOSTS and os.geteuid() != 0:
                continue  # network namespaces need root: the rows say NaN
            rows[key].append(run(f"{key}_{trial}", durations[duration], *extra, observer=observer,
                                 hosts=key in ON_HOSTS))
    speed = analysis_speed(rows["composed"][0]["out"])
    tuning = tuning_speed()  # once: it takes minutes
    table = table_of(rows)
    table[f"tuning: 20 generations x 16 candidates x 50 scenarios of 3 s ({tuning['scenarios']}), whole [s]"] = \
        stats([tuning["whole"]])
    table[f"analysis: sc_bag read+decode {speed['messages']} msgs [s]"] = stats([speed["sc_bag_s"]])
    table["analysis: rosbags AnyReader read+decode [s]"] = stats([speed["rosbags_s"]])
    width = max(len(k) for k in table)
    lines = [f"{'measure'.ljust(width)}     median   [min, max]   "
             f"({args.trials} trials, lock-step {args.duration:g} s, real time {args.realtime_duration:g} s)"]
    for key, s in table.items():
        lines.append(f"{key.ljust(width)}  {s['median']:9.3f}   [{s['min']:.3f}, {s['max']:.3f}]")
    verdicts = targets(table)
    lines.append("\ntargets of the composition and the studies issues (medians):")
    lines += [f"  {'met    ' if met else 'NOT MET'}  {target}" for target, met in verdicts]
    text = "\n".join(lines)
    print(text)
    (OUT / "bench.json").write_text(json.dumps({"table": table, "trials": rows, "targets": dict(verdicts)},
                                               indent=2, default=str))
    (OUT / "bench.txt").write_text(text + "\n")
    return 0 if all(met for _, met in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
