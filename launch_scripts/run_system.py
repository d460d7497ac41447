#!/usr/bin/env python3
"""Run one scenario of the slider-crank system as a real distributed system: the command line of the
launcher sc_launch (= ``ros2 run sc_launch run_system``; its options: ``--help``, docs/operations.md).

    run_system.py --controller adaptive --case load --duration 3 --param controller.k_gain=0.8
"""

import sys

from sc_launch.cli import main

if __name__ == "__main__":
    sys.exit(main())
