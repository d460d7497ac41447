"""The compiled kernels of the model give the interpreted functions' results bit for bit (the link's blocks too:
a lossy, late link with an outage)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
from sc_system.reference_loop import make_setup, run_reference

LINK = {"latency": 0.003, "jitter": 0.0005, "sample_loss": 0.05, "command_loss": 0.05, "outage_starts": (0.1,),
        "outage_ends": (0.13,), "seed": 7}
SCRIPT = """
import json, sys
from sc_system.reference_loop import make_setup, run_reference
trace = run_reference(make_setup("adaptive", "load_disturbance", link_overrides=LINK), 0.2)
print(json.dumps({name: [float.hex(float(v)) for v in values] for name, values in trace.items()}))
"""


def test_compiled_and_interpreted_reference_loops_are_bit_identical():
    compiled = run_reference(make_setup("adaptive", "load_disturbance", link_overrides=LINK), 0.2)
    result = subprocess.run([sys.executable, "-c", f"LINK = {LINK!r}" + SCRIPT], capture_output=True, text=True,
                            timeout=300, env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    assert result.returncode == 0, result.stderr
    interpreted = {name: np.array([float.fromhex(v) for v in values])
                   for name, values in json.loads(result.stdout).items()}
    assert len(compiled["time"]) == 201
    for name, values in compiled.items():
        assert np.array_equal(values, interpreted[name]), name  # every sample, every bit
