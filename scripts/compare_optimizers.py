"""CMA-ES (cma, what study.py --tune uses) against scipy's differential evolution on a tuning problem, at the same
budget: generations x population candidates, each generation one batch on the batch engine, the same unit box, the
same judgement (sc_study.tune). Prints the best objective after each generation for both, and the wall times.

    pip install scipy==1.17.1   # (not a dependency of the project: only this comparison needs it)
    python scripts/compare_optimizers.py ros2_ws/src/sc_study/config/tune_step.yaml
"""

from __future__ import annotations

import sys
import time

import numpy as np
from sc_study.study import METRICS
from sc_study.tune import evaluate, search, shipped_gains
from sc_study.tune_spec import load_tunings


def differential_evolution(tuning) -> tuple[list[float], float]:
    """scipy's DE, vectorised (a generation is one batch), population and generations as the spec's; the best
    objective after each generation, and the wall time [s]."""
    from scipy.optimize import differential_evolution as de

    started, best, history = time.monotonic(), [np.inf], []
    n = len(tuning.gains)

    def batch(points: np.ndarray) -> np.ndarray:  # points: (n, candidates)
        candidates = [{g.key: g.value(float(u)) for g, u in zip(tuning.gains, column, strict=True)}
                      for column in points.T]
        fitness = np.array([j.fitness for j in evaluate(tuning, candidates)])
        best[0] = min(best[0], float(fitness.min()))
        history.append(best[0])
        return fitness

    # DE's population is popsize x n; its first generation is the initial population (the shipped gains in it, as
    # CMA-ES starts from them), then maxiter more.
    start = [g.unit(v) for g, v in zip(tuning.gains, shipped_gains(tuning).values(), strict=True)]
    de(batch, [(0.0, 1.0)] * n, x0=start, vectorized=True, updating="deferred", seed=tuning.seed, polish=False,
       popsize=max(1, round(tuning.population / n)), maxiter=tuning.generations - 1, tol=0.0, atol=0.0)
    return history, time.monotonic() - started


def main() -> None:
    tuning = load_tunings(sys.argv[1], METRICS[:-2])[0]  # (the first law of the spec)
    started = time.monotonic()
    _, _, history = search(tuning)
    cma_time = time.monotonic() - started
    de_history, de_time = differential_evolution(tuning)
    cma_best = [h["best_so_far"] for h in history]
    print("| generation | CMA-ES best | differential evolution best |\n|---|---|---|")
    for g in range(max(len(cma_best), len(de_history))):
        a = f"{cma_best[g]:.4g}" if g < len(cma_best) else ""
        b = f"{de_history[g]:.4g}" if g < len(de_history) else ""
        print(f"| {g + 1} | {a} | {b} |")
    de_population = max(1, round(tuning.population / len(tuning.gains))) * len(tuning.gains)
    print(f"\nwall time: CMA-ES {cma_time:.0f} s, differential evolution {de_time:.0f} s "
          f"(population {tuning.population}; DE's {de_population})")


if __name__ == "__main__":
    main()
