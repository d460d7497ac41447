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
        rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:args.top]
        for (filename, line, function), (_, calls, own, _cumulative, _) in rows:
            where = f"{pathlib.Path(filename).name}:{line}" if line else filename
            print(f"  {100 * own / total:5.1f} %  {own / steps * 1e6:7.1f} us/step  {calls:8d} calls  "
                  f"{function} ({where})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
