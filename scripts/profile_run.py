#!/usr/bin/env python3
"""make profile: where a lock-step run's time goes, node by node.

Runs launch_scripts/run_system.py once with every process under cProfile ($SC_PROFILE_DIR, see
sc_runtime.process.run_components: stats per process, named after its first node), then prints each
process's CPU time per 200 us step (the middleware's threads included, from the run reports) and the
functions with the most time of their own. cProfile slows Python code down, so the shares, not the absolute times,
are the result; `make bench` measures the speed without it.

    python scripts/profile_run.py [--duration 3] [--top 12] [-- run_system options, e.g. --pin]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import pstats
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "profile"
NODES = ("plant_node", "foc_node", "position_controller_node", "recorder")
NODE_MODULES = {"plant_node.py", "foc_node.py", "position_controller_node.py", "outputs.py", "goals.py"}
KERNEL_MODULES = {"drive.py", "foc.py", "position.py", "computed_torque.py", "sensors.py", "plant.py", "link.py",
                  "serialize.py", "predictor.py", "cascade.py"}
# Where the period goes, by what the code is for (the table of docs/performance.md, "Where the period goes").
CATEGORIES = ("middleware: publish", "middleware: take", "exchange in the process: hot ports, queues",
              "CDR encode / decode", "input ports, pacing, joins", "the nodes' Python", "compiled kernels: their calls",
              "recorder: its callbacks, its pipe", "rclpy's executor (serving every 50 ms)",
              "start-up: numba loading / compiling", "idle: sleeps and waits", "other")


def category(filename: str, function: str) -> str:
    """The category of CATEGORIES a profiled function's own time belongs to."""
    name = pathlib.Path(filename).name
    if name in ("ffi.py", "ir.py") or "numba/core" in filename or "llvmlite" in filename:
        return "start-up: numba loading / compiling"
    if "publish_raw" in function or (name == "publisher.py" and function == "publish"):
        return "middleware: publish"
    if "take_message" in function or (name == "writer_filter.py" and function == "take") or function == "string_at":
        return "middleware: take"
    if (name == "hot.py" and function in ("publish", "take_all")) or (
            name == "executor.py" and function in ("deliver", "queue_topic", "_take_queued", "_take_batched",
                                                   "_queue_all")):
        return "exchange in the process: hot ports, queues"
    if name == "cdr.py" or "pack" in function:
        return "CDR encode / decode"
    if name in ("ports.py", "pacing.py", "joins.py", "lockstep.py"):
        return "input ports, pacing, joins"
    if name in NODE_MODULES:
        return "the nodes' Python"
    if name in KERNEL_MODULES:
        return "compiled kernels: their calls"
    if name in ("recorder.py", "writer_process.py"):
        return "recorder: its callbacks, its pipe"
    if "time.sleep" in function or "_pybind11.wait" in function:
        return "idle: sleeps and waits"
    if "rclpy" in filename:
        return "rclpy's executor (serving every 50 ms)"
    return "other"


def by_category(stats: pstats.Stats, steps: float) -> dict[str, float]:
    """Own time per step [us] of each category (cProfile's times: for the shares)."""
    totals = dict.fromkeys(CATEGORIES, 0.0)
    for (filename, _line, function), (_, _calls, own, _cumulative, _) in stats.stats.items():
        totals[category(filename, function)] += own / steps * 1e6
    return totals


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    parser.add_argument("--top", type=int, default=12, help="functions shown per node")
    parser.add_argument("run_system_args", nargs="*", help="passed on to run_system.py (after --)")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 50))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    profiles = OUT / "prof"
    for old in profiles.glob("*.prof"):
        old.unlink()
    env = {**os.environ, "SC_PROFILE_DIR": str(profiles)}
    result = subprocess.run([sys.executable, str(ROOT / "launch_scripts" / "run_system.py"), "--overwrite",
                             "--duration", str(args.duration), "--out", str(OUT / "run"), *args.run_system_args],
                            env=env, capture_output=True, text=True, timeout=900)
    if result.returncode != 0:
        print(result.stdout, file=sys.stderr)
        print(f"profile_run: run_system failed (exit {result.returncode})", file=sys.stderr)
        return 1
    reports = json.loads((OUT / "run" / "run.json").read_text())["reports"]
    steps = reports["plant_node"]["metrics"]["steps"]
    print(f"{steps:.0f} steps; real-time factor under the profiler "
          f"{reports['plant_node']['metrics']['real_time_factor']:.3f}")
    for node in NODES:
        path = profiles / f"{node}.prof"
        if not path.exists():  # composed with another node: profiled in that node's process
            continue
        cpu = reports[node]["metrics"].get("cpu_time", 0.0) / steps * 1e6
        print(f"\n== the process of {node}: {cpu:.0f} us of CPU per step; own time of its top functions:")
        stats = pstats.Stats(str(path))
        total = stats.total_tt
        print("  where the time goes [us/step under cProfile]: " + ", ".join(
            f"{k} {v:.1f}" for k, v in by_category(stats, steps).items() if v >= 0.05))
        rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:args.top]
        for (filename, line, function), (_, calls, own, _cumulative, _) in rows:
            where = f"{pathlib.Path(filename).name}:{line}" if line else filename
            print(f"  {100 * own / total:5.1f} %  {own / steps * 1e6:7.1f} us/step  {calls:8d} calls  "
                  f"{function} ({where})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
