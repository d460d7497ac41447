"""The three position laws side by side on the paper's 0.1 m step in its three cases (the reference loop, shipped
gains): final error, overshoot, when the slider stays within 0.5 mm, peak |iq*|, as a markdown table (docs/model.md).

    python scripts/compare_laws.py [--duration 3.0]
"""

from __future__ import annotations

import argparse

import numpy as np
from sc_controller.laws.gains import MODES
from sc_system.reference_loop import make_setup, run_reference

CASES = ("nominal", "load", "load_disturbance")
BAND = 0.5e-3  # [m] the paper's adaptive controller's final error


def step_figures(mode: str, case: str, duration: float) -> tuple[float, float, float, float]:
    """(final error [mm], overshoot past the target [mm], time from which |error| <= BAND [s], peak |iq*| [A])."""
    setup = make_setup(mode, case)
    trace = run_reference(setup, duration)
    error = trace["slider_position"] - setup.target_position
    direction = np.sign(setup.target_position - trace["slider_position"][0])
    outside = np.flatnonzero(np.abs(error) > BAND)
    settled = trace["time"][outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(error) else (
        np.nan if len(outside) else 0.0)
    return (error[-1] * 1e3, max(0.0, float(np.max(direction * error))) * 1e3, float(settled),
            float(np.max(np.abs(trace["iq_ref"]))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run (3.0)")
    duration = parser.parse_args().duration
    for case in CASES:
        for mode in MODES:
            final, overshoot, settled, peak = step_figures(mode, case, duration)
            within = "never" if np.isnan(settled) else f"{settled:.2f}"
            print(f"| {case} | {mode} | {final:+.3f} | {overshoot:.2f} | {within} | {peak:.2f} |")


if __name__ == "__main__":
    main()
