#!/usr/bin/env python3
"""make bench: the lock-step loop's speed against its floor, measured side by side in one run.

Per trial (trials interleaved, so machine noise hits every row alike): how often the machine
stalls a sleeping process (its noise, measured, not assumed); the rclpy round-trip
floor between two processes (free and on one CPU); the single-process reference loop; the
distributed lock-step run at 5 kHz / 1 kHz without and with the recorder, free and with
run_system --pin, with each process's CPU time per step (where the time goes); the real-time
mode with the recorder.
Then the analysis speed: the project's bag reader against rosbags' AnyReader on one bag.
Reports medians and [min, max] over the trials, writes runs/bench/bench.json, then judges the
performance issue's targets on the medians: the exit status is 1 while one is not met.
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

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "bench"
# Real time at 5 kHz / 1 kHz on this 2-core machine: a current loop that tolerates the 1-10 samples of
# command delay seen here (500 Hz goes unstable under them), and watchdog / over-current limits above
# what normal running shows here (command ages up to ~0.13 s, current overshoots to ~12 A); the
# lock-step run it is compared with uses the same FOC bandwidth.
REALTIME = ("--param", "foc.current_bandwidth=150.0", "--param", "plant.pwm_watchdog=0.25",
            "--param", "plant.drive_current_limit=25.0")


def floor(n: int, pinned: bool = False) -> dict[str, float]:
    """Round trip DriveState -> PwmCommand between two processes [s]; ``pinned``: both on one CPU."""
    cpu = {min(os.sched_getaffinity(0))}

    def start(*args: str, **kwargs) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "pingpong.py"), *args], **kwargs)
        if pinned:
            os.sched_setaffinity(proc.pid, cpu)  # before its middleware starts a thread
        return proc

    echo = start("echo", "120")
    try:
        ping = start("ping", str(n), stdout=subprocess.PIPE, text=True)
        out, _ = ping.communicate(timeout=120)
        if ping.returncode != 0:
            raise RuntimeError(f"pingpong ping exited with {ping.returncode}")
    finally:
        echo.kill()
        echo.wait()
    samples = sorted(json.loads(out))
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
    start = time.perf_counter()
    run_reference(setup, duration)
    return {"real_time_factor": duration / (time.perf_counter() - start)}


def distributed(name: str, duration: float, *extra: str) -> dict:
    out = OUT / name
    result = subprocess.run([sys.executable, str(ROOT / "launch_scripts" / "run_system.py"), "--duration",
                             str(duration), "--out", str(out), *extra], capture_output=True, text=True, timeout=600)
    run = json.loads((out / "run.json").read_text())
    if result.returncode != 0:
        raise RuntimeError(f"{name}: {result.stdout}")
    plant = run["reports"]["plant_node"]["metrics"]
    cpu = {node: report["metrics"]["cpu_time"] / plant["steps"] for node, report in run["reports"].items()
           if "cpu_time" in report["metrics"]}
    ctrl = run["reports"]["position_controller_node"]["metrics"]
    lost = {}
    if "recorder" in run["reports"]:
        recorded = run["reports"]["recorder"]["received"]
        for node in ("plant_node", "foc_node", "position_controller_node"):
            for topic, n in run["reports"][node]["published"].items():
                if recorded.get(topic, 0) != n:
                    lost[topic] = n - recorded.get(topic, 0)
    return {**plant, "final_slider_error": ctrl["final_slider_error"], "lost": lost, "out": str(out),
            "cpu_per_step": cpu, "foc_fault": run["reports"]["foc_node"]["metrics"].get("fault", 0.0)}


def iae(bag: str) -> float:
    from sc_bag.analyze import load_run, run_metrics

    return run_metrics(load_run(bag))["iae"]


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


def targets(table: dict[str, dict[str, float]]) -> list[tuple[str, bool]]:
    """Issue #4's "what it must show", judged on the medians of ``table``: (target, met)."""
    rtf = table["lock-step --pin + recorder: real-time factor"]["median"]
    p99 = table["real time: command latency p99 [us]"]["median"]
    missed = table["real time: missed deadlines [% of steps]"]["median"]
    error = table["real time - lock-step: final error [mm]"]["median"]
    lost = max(table["messages lost with the recorder"]["max"], table["messages lost with the recorder, --pin"]["max"])
    return [
        (f"lock-step + recorder, 5 kHz / 1 kHz: real-time factor >= 1.0 (median, --pin: {rtf:.3f})", rtf >= 1.0),
        (f"zero messages lost with the recorder (most in a trial: {lost:g})", lost == 0),
        (f"real time: p99 command latency and missed deadlines reported ({p99:.0f} us, {missed:.1f} %)",
         math.isfinite(p99) and math.isfinite(missed)),
        (f"real time: final error within 1 mm of lock-step's (median: {error:+.3f} mm)", abs(error) <= 1.0),
    ]


def stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    OUT.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list] = {k: [] for k in ("stalls", "floor", "floor_pinned", "reference", "lockstep", "lockstep_rec",
                                             "lockstep_pin", "lockstep_pin_rec", "lockstep_delay_rec",
                                             "lockstep_150", "realtime_rec")}
    for trial in range(args.trials):
        print(f"trial {trial + 1}/{args.trials} ...", flush=True)
        rows["stalls"].append(machine_stalls())
        rows["floor"].append(floor(3000))
        rows["floor_pinned"].append(floor(3000, pinned=True))
        rows["reference"].append(reference(1.0))
        rows["lockstep"].append(distributed(f"lockstep_{trial}", args.duration, "--no-record"))
        rows["lockstep_rec"].append(distributed(f"lockstep_rec_{trial}", args.duration))
        rows["lockstep_pin"].append(distributed(f"lockstep_pin_{trial}", args.duration, "--pin", "--no-record"))
        rows["lockstep_pin_rec"].append(distributed(f"lockstep_pin_rec_{trial}", args.duration, "--pin"))
        rows["lockstep_delay_rec"].append(distributed(f"lockstep_delay_rec_{trial}", args.duration,
                                                      "--param", "plant.actuation_delay=true"))
        rows["lockstep_150"].append(distributed(f"lockstep_150_{trial}", args.duration, REALTIME[0], REALTIME[1]))
        rows["realtime_rec"].append(distributed(f"realtime_rec_{trial}", args.duration, "--mode", "realtime",
                                                *REALTIME))
    rt_iae = [iae(r["out"]) - iae(lk["out"]) for r, lk in zip(rows["realtime_rec"], rows["lockstep_150"], strict=True)]
    speed = analysis_speed(rows["lockstep_rec"][0]["out"])
    table = {
        "machine: 5 ms sleeps late by > 10 ms, per second": stats([r["per_second"] for r in rows["stalls"]]),
        "machine: the longest of them [ms]": stats([r["max"] * 1e3 for r in rows["stalls"]]),
        "machine: time lost to them [%]": stats([100 * r["lost_fraction"] for r in rows["stalls"]]),
        "floor round trip p50 [us]": stats([r["p50"] * 1e6 for r in rows["floor"]]),
        "floor round trip p99 [us]": stats([r["p99"] * 1e6 for r in rows["floor"]]),
        # A plain step needs one plant -> FOC -> plant round trip, a position tick (1 in 5) one more through the
        # controller: with no computation at all, lock-step could not beat Tc / (1.2 x the floor).
        "floor bound on the lock-step real-time factor": stats([200e-6 / (1.2 * r["p50"]) for r in rows["floor"]]),
        "floor, both on one CPU: round trip p50 [us]": stats([r["p50"] * 1e6 for r in rows["floor_pinned"]]),
        "floor, both on one CPU: round trip p99 [us]": stats([r["p99"] * 1e6 for r in rows["floor_pinned"]]),
        "floor bound, one CPU": stats([200e-6 / (1.2 * r["p50"]) for r in rows["floor_pinned"]]),
        "reference loop real-time factor": stats([r["real_time_factor"] for r in rows["reference"]]),
    }
    for key, label in (("lockstep", "lock-step"), ("lockstep_rec", "lock-step + recorder"),
                       ("lockstep_pin", "lock-step --pin"), ("lockstep_pin_rec", "lock-step --pin + recorder"),
                       ("lockstep_delay_rec", "option one-sample delay + recorder")):
        r = rows[key]
        table[f"{label}: real-time factor"] = stats([x["real_time_factor"] for x in r])
        table[f"{label}: step (plant->FOC->plant) p50 [us]"] = stats([x["exchange_p50"] * 1e6 for x in r])
        table[f"{label}: step p99 [us]"] = stats([x["exchange_p99"] * 1e6 for x in r])
        table[f"{label}: position tick (+ controller) p50 [us]"] = stats(
            [x["exchange_position_tick_p50"] * 1e6 for x in r])
        table[f"{label}: position tick p99 [us]"] = stats([x["exchange_position_tick_p99"] * 1e6 for x in r])
        table[f"{label}: step p50 / floor p50"] = stats(
            [x["exchange_p50"] / f["p50"] for x, f in zip(r, rows["floor"], strict=True)])
    # Where the time goes: CPU time of each process (all its threads) per 200 us step.
    for key, label in (("lockstep_rec", "lock-step + recorder"), ("lockstep_pin", "lock-step --pin"),
                       ("lockstep_pin_rec", "lock-step --pin + recorder")):
        for node in ("plant_node", "foc_node", "position_controller_node", "recorder"):
            values = [x["cpu_per_step"][node] * 1e6 for x in rows[key] if node in x["cpu_per_step"]]
            if values:
                table[f"{label}: CPU per step, {node} [us]"] = stats(values)
        chain = [sum(x["cpu_per_step"].get(n, 0.0) for n in ("plant_node", "foc_node", "position_controller_node"))
                 * 1e6 for x in rows[key]]
        table[f"{label}: CPU per step, the three nodes [us]"] = stats(chain)
    table["--pin speed-up with the recorder (RTF pinned / not)"] = stats(
        [a["real_time_factor"] / b["real_time_factor"] for a, b in zip(rows["lockstep_pin_rec"], rows["lockstep_rec"],
                                                                      strict=True)])
    table["recorder overhead (RTF without / with)"] = stats(
        [a["real_time_factor"] / b["real_time_factor"] for a, b in zip(rows["lockstep"], rows["lockstep_rec"],
                                                                      strict=True)])
    table["messages lost with the recorder"] = stats([float(sum(x["lost"].values())) for x in rows["lockstep_rec"]])
    table["messages lost with the recorder, --pin"] = stats(
        [float(sum(x["lost"].values())) for x in rows["lockstep_pin_rec"]])
    r = rows["realtime_rec"]
    table["real time: achieved loop rate [Hz]"] = stats([x["achieved_rate"] for x in r])
    table["real time: command latency p50 [us]"] = stats([x.get("latency_p50", float("nan")) * 1e6 for x in r])
    table["real time: command latency p99 [us]"] = stats([x.get("latency_p99", float("nan")) * 1e6 for x in r])
    table["real time: command latency max [us]"] = stats([x.get("latency_max", float("nan")) * 1e6 for x in r])
    table["real time: missed deadlines [% of steps]"] = stats([100 * x["missed_deadlines"] / x["steps"] for x in r])
    table["real time: largest command age at a deadline [ms]"] = stats([x["command_age_max"] * 1e3 for x in r])
    table["real time: drive tripped (0 = never)"] = stats([x["fault"] for x in r])
    # The FOC's current-command watchdog (50 ms): a stall of the controller latches iq* at zero for the rest of
    # the run (nobody resets it in the bench), and that trial's final error is then far from lock-step's.
    table["real time: FOC command watchdog tripped (0 = never)"] = stats([x["foc_fault"] for x in r])
    table["real time - lock-step: final error [mm]"] = stats(
        [(a["final_slider_error"] - b["final_slider_error"]) * 1e3 for a, b in zip(r, rows["lockstep_150"],
                                                                                 strict=True)])
    table["real time - lock-step: IAE [rad s]"] = stats(rt_iae)
    table[f"analysis: sc_bag read+decode {speed['messages']} msgs [s]"] = stats([speed["sc_bag_s"]])
    table["analysis: rosbags AnyReader read+decode [s]"] = stats([speed["rosbags_s"]])
    table["analysis: rosbags / sc_bag time"] = stats([speed["rosbags_s"] / speed["sc_bag_s"]])
    width = max(len(k) for k in table)
    lines = [f"{'measure'.ljust(width)}   median   [min, max]   ({args.trials} trials, {args.duration:g} s runs)"]
    for key, s in table.items():
        lines.append(f"{key.ljust(width)}  {s['median']:8.3f}   [{s['min']:.3f}, {s['max']:.3f}]")
    text = "\n".join(lines)
    print(text)
    verdicts = targets(table)
    print("\ntargets of the performance issue:")
    for target, met in verdicts:
        print(f"  {'met    ' if met else 'NOT MET'}  {target}")
    (OUT / "bench.json").write_text(json.dumps({"table": table, "trials": rows,
                                                "targets": dict(verdicts)}, indent=2, default=str))
    (OUT / "bench.txt").write_text(text + "\n")
    return 0 if all(met for _, met in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
