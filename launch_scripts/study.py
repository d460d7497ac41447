#!/usr/bin/env python3
"""Run a robustness study: the scenarios of SPEC.yaml on the batch engine (sc_study.study).

    study.py ros2_ws/src/sc_study/config/load_force.yaml --out runs/study/load_force [--workers 2] [--verify 3]
"""

import sys

from sc_study.study import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
