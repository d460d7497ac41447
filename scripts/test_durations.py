#!/usr/bin/env python3
"""Where make test's time goes: pytest's ``--durations=0`` lines of a log, summed per test file.

    python scripts/test_durations.py runs/tests/durations.txt            # a markdown table, slowest first
    python scripts/test_durations.py BEFORE.txt AFTER.txt                # two logs side by side

Each row: the file, its tests' setup + call + teardown seconds (each test's own wall time, on whichever
worker ran it) and its share of the sum; the last row the sum. ``make test-durations`` writes the log.
"""

from __future__ import annotations

import re
import sys
from collections import defaultdict

LINE = re.compile(r"^\s*([0-9.]+)s (setup|call|teardown)\s+(\S+?)::")


def per_file(path: str) -> dict[str, float]:
    """Seconds per test file of a pytest log with ``--durations=0``."""
    seconds: dict[str, float] = defaultdict(float)
    with open(path, encoding="utf-8", errors="replace") as log:
        for line in log:
            match = LINE.match(line)
            if match:
                seconds[match.group(3)] += float(match.group(1))
    if not seconds:
        raise SystemExit(f"test_durations: {path}: no '--durations=0' lines in it")
    return dict(seconds)


def main(argv: list[str]) -> int:
    if not 1 <= len(argv) <= 2:
        print("test_durations: usage: test_durations.py LOG [AFTER_LOG]", file=sys.stderr)
        return 2
    tables = [per_file(path) for path in argv]
    files = sorted(set().union(*tables), key=lambda f: -max(t.get(f, 0.0) for t in tables))
    if len(tables) == 1:
        total = sum(tables[0].values())
        print("| test file | seconds | share |\n|---|---|---|")
        for name in files:
            print(f"| {name} | {tables[0][name]:.1f} | {100 * tables[0][name] / total:.1f} % |")
        print(f"| all | {total:.1f} | |")
        return 0
    print("| test file | before [s] | after [s] |\n|---|---|---|")
    for name in files:
        before, after = (f"{t[name]:.1f}" if name in t else "–" for t in tables)
        print(f"| {name} | {before} | {after} |")
    print(f"| all | {sum(tables[0].values()):.1f} | {sum(tables[1].values()):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
