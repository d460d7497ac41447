"""study.py --tune TUNE.yaml --out DIR: tune a law's gains over a study's scenarios with CMA-ES (the ``cma`` package).

Each generation's candidates, every one over every scenario, are one study on the batch engine (in this process, or
chunk by chunk on Dask with --workers / --scheduler). A candidate is judged by the objective, the aggregate of
|metric| over its scenarios (sc_study.tune_spec), provided that it meets every constraint in every scenario; one that
does not ranks behind every one that does, by how far it misses (CMA-ES sees PENALTY + the misses). The search runs
in the unit box of the gains (log-scaled where the spec says so), from the shipped gains where they lie inside it.
The same spec and seed give the same gains, in-process and on a cluster (the scenarios' figures are the same bits).

Writes into DIR: tuned.yaml (the best gains as a ROS parameter file: ``ros2 run ... --params-file``, run_system
``--params-file``), generations.csv and objective.png (the objective per generation), before/ and after/ (the
scenarios with the shipped and the tuned gains: scenarios.csv and the maps), summary.json and the one-page
summary.md. Exit code 0; 3 when no candidate met the constraints (the best one's figures are written and said).
"""

from __future__ import annotations

import csv
import json
import math
import pathlib
import sys
import time
from dataclasses import dataclass

import numpy as np

from sc_study.spec import Scenario, SpecError, Study, base_values, scenario_setup, study_tables
from sc_study.tune_spec import Tuning

PENALTY = 1.0e9  # added to the misses of a candidate that breaks a constraint: behind every one that does not
EXIT_INFEASIBLE = 3  # no candidate met the constraints
NODE_SECTIONS = {"plant": "/**/plant_node", "foc": "/**/foc_node", "controller": "/**/position_controller_node"}


@dataclass
class Judgement:
    """A candidate's figures: its gains, objective, misses of the constraints (0: it meets them all), why, and its
    scenarios' rows."""

    gains: dict
    objective: float
    misses: float
    reasons: list[str]
    rows: list[dict]

    @property
    def feasible(self) -> bool:
        return self.misses == 0.0 and math.isfinite(self.objective)

    @property
    def fitness(self) -> float:
        """What CMA-ES minimises."""
        return self.objective if self.feasible else PENALTY + self.misses


def aggregate(values: np.ndarray, how: str) -> float:
    """max, mean or pNN of ``values`` (NaN -> inf: a scenario without a figure is the worst)."""
    values = np.where(np.isfinite(values), values, np.inf)
    if how == "max":
        return float(np.max(values))
    if how == "mean":
        return float(np.mean(values))
    return float(np.percentile(values, float(how[1:]), method="higher"))


def judge(tuning: Tuning, gains: dict, rows: list[dict]) -> Judgement:
    """The objective and the constraints' misses of one candidate from its scenarios' rows (sc_study.study)."""
    objective = aggregate(np.array([abs(float(r[tuning.objective.metric])) for r in rows]), tuning.objective.aggregate)
    misses, reasons = 0.0, []
    for flag in tuning.flags:
        count = sum(bool(r[flag]) for r in rows)
        if count:
            misses += count
            reasons.append(f"{flag} in {count} of {len(rows)} scenarios")
    for bound in tuning.bounds:
        values = np.array([float(r[bound.metric]) for r in rows])
        over = np.zeros_like(values)
        if bound.high is not None:
            over = np.maximum(over, values - bound.high)
        if bound.low is not None:
            over = np.maximum(over, bound.low - values)
        over = np.where(np.isfinite(over), over, 1.0e6)  # no figure: a large miss
        scale = max(abs(bound.high if bound.high is not None else bound.low), 1e-12)
        if np.any(over > 0.0):
            misses += float(np.sum(over[over > 0.0])) / scale
            worst = values[int(np.argmax(over))]
            reasons.append(f"{bound.metric} {worst:.4g} beyond "
                           f"{'[' + format(bound.low, 'g') if bound.low is not None else '(-inf'}, "
                           f"{format(bound.high, 'g') + ']' if bound.high is not None else 'inf)'} in "
                           f"{int(np.sum(over > 0.0))} of {len(rows)} scenarios")
    if not math.isfinite(objective):
        reasons.append(f"{tuning.objective.metric} has no figure in some scenario")
    return Judgement(gains, objective, misses, reasons, rows)


def evaluate(tuning: Tuning, candidates: list[dict], client=None, threads: int = 0,
             over: Study | None = None) -> list[Judgement]:
    """Every candidate (NODE.NAME -> value) over every scenario of the tuning (or of ``over``), as one study; their
    judgements."""
    from sc_study.study import run_study

    over = tuning.study if over is None else over
    tables = study_tables()
    base = base_values(over.case, tables)
    per = len(over.scenarios)
    scenarios, usable, refused = [], [], {}
    for c, gains in enumerate(candidates):
        values = [{**s.values, "controller.mode": tuning.mode, **gains} for s in over.scenarios]
        try:  # a candidate whose whole setting a node refuses is not run (nor any of its scenarios)
            scenario_setup(Scenario(0, values[0]), over.case, tables, base)
        except SpecError as error:
            refused[c] = str(error).split(": ", 1)[-1]
            continue
        usable.append(c)
        scenarios += [Scenario(len(scenarios) + j, v) for j, v in enumerate(values)]
    keys = (*over.keys, "controller.mode", *(g.key for g in tuning.gains))
    rows = run_study(Study(over.duration, over.case, keys, scenarios, tuning.spec),
                     client=client, threads=threads) if scenarios else []
    judgements = []
    for c, gains in enumerate(candidates):
        if c in refused:
            judgements.append(Judgement(gains, math.inf, PENALTY, [f"refused: {refused[c]}"], []))
            continue
        start = usable.index(c) * per
        own = [{**r, "scenario": r["scenario"] - start} for r in rows[start:start + per]]
        judgements.append(judge(tuning, gains, own))
    return judgements


def shipped_gains(tuning: Tuning) -> dict:
    """The gains a run has when nobody tunes them (the parameter files' defaults)."""
    base = base_values(tuning.study.case, study_tables())
    return {gain.key: float(base[gain.key]) for gain in tuning.gains}


def search(tuning: Tuning, client=None, threads: int = 0, progress=None) -> tuple[Judgement, Judgement, list[dict]]:
    """(the shipped gains' judgement, the best candidate's, one record per generation)."""
    import cma

    shipped = evaluate(tuning, [shipped_gains(tuning)], client, threads)[0]
    start = [gain.unit(shipped.gains[gain.key]) for gain in tuning.gains]
    options = {"bounds": [0.0, 1.0], "popsize": tuning.population, "seed": tuning.seed, "verbose": -9,
               "tolfun": 0.0, "tolx": 1e-9, "tolfunhist": 0.0, "tolstagnation": 10**9}
    strategy = cma.CMAEvolutionStrategy(start, tuning.sigma, options)
    best, history = shipped, []
    for generation in range(1, tuning.generations + 1):
        points = strategy.ask()
        candidates = [{gain.key: gain.value(float(u)) for gain, u in zip(tuning.gains, point, strict=True)}
                      for point in points]
        judgements = evaluate(tuning, candidates, client, threads)
        strategy.tell(points, [j.fitness for j in judgements])
        leader = min(judgements, key=lambda j: j.fitness)
        if leader.fitness < best.fitness:
            best = leader
        history.append({"generation": generation, "candidates": len(judgements),
                        "feasible": sum(j.feasible for j in judgements),
                        "generation_best": leader.objective if leader.feasible else math.nan,
                        "best_so_far": best.objective if best.feasible else math.nan,
                        **{gain.key: best.gains[gain.key] for gain in tuning.gains}})
        if progress is not None:
            progress(generation, tuning.generations, best)
        if strategy.stop().get("tolx"):  # the search has converged to a point
            break
    return shipped, best, history


def parameter_file(tuning: Tuning, best: Judgement, path: pathlib.Path) -> None:
    """The best gains (and the mode) as a ROS 2 parameter file, a section per node."""
    import yaml

    sections: dict[str, dict] = {}
    for key, value in {"controller.mode": tuning.mode, **best.gains}.items():
        node, name = key.split(".", 1)
        sections.setdefault(NODE_SECTIONS[node], {"ros__parameters": {}})["ros__parameters"][name] = value
    head = (f"# Tuned by study.py --tune: {tuning.objective.aggregate} |{tuning.objective.metric}| = "
            f"{best.objective:.6g} over {len(tuning.study.scenarios)} scenarios"
            f"{'' if best.feasible else ' (NOT meeting the constraints: ' + '; '.join(best.reasons) + ')'}\n")
    path.write_text(head + yaml.safe_dump(sections, sort_keys=False))


def plot_history(history: list[dict], path: pathlib.Path, metric: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 3.5))
    generations = [h["generation"] for h in history]
    axis.semilogy(generations, [h["generation_best"] for h in history], "o", label="best of the generation")
    axis.semilogy(generations, [h["best_so_far"] for h in history], "-", label="best so far")
    axis.set_xlabel("generation")
    axis.set_ylabel(f"objective (|{metric}|)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def map_gains(tuning: Tuning, shipped: Judgement, best: Judgement, out: pathlib.Path, client=None,
              threads: int = 0) -> dict[str, int]:
    """The shipped and the tuned gains over the tuning's maps (out/before, out/after: scenarios.csv, summary.md and
    the maps of sc_study.maps); how many of the maps' scenarios each ends within 0.5 mm without a trip."""
    from sc_study.maps import report
    from sc_study.study import TOLERANCE, write_results

    within = {}
    for name, judgement in (("before", shipped), ("after", best)):
        started = time.monotonic()
        rows = evaluate(tuning, [judgement.gains], client, threads, tuning.maps)[0].rows
        if not rows:
            continue
        summary = write_results(tuning.maps, rows, out / name, time.monotonic() - started)
        report(rows, summary, out / name)
        within[name] = sum(not r["tripped"] and not r["diverged"] and abs(r["final_error"]) <= TOLERANCE for r in rows)
    return within


def write_tuning(tuning: Tuning, shipped: Judgement, best: Judgement, history: list[dict], out: pathlib.Path,
                 wall_time: float, within: dict[str, int]) -> dict:
    """Every file of the tuning into ``out`` (the maps: :func:`map_gains`, first); returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    parameter_file(tuning, best, out / "tuned.yaml")
    with open(out / "generations.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=list(history[0]) if history else ["generation"])
        writer.writeheader()
        writer.writerows(history)
    if history:
        plot_history(history, out / "objective.png", tuning.objective.metric)
    figures = {name: {"gains": j.gains, "objective": j.objective, "feasible": j.feasible, "reasons": j.reasons}
               for name, j in (("shipped", shipped), ("tuned", best))}
    summary = {"spec": tuning.spec, "mode": tuning.mode, "scenarios": len(tuning.study.scenarios),
               "generations": len(history), "population": tuning.population, "seed": tuning.seed,
               "evaluated": sum(h["candidates"] for h in history), "wall_time": wall_time, **figures,
               "maps": {"scenarios": len(tuning.maps.scenarios), "within_0.5_mm": within}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    objective = f"{tuning.objective.aggregate} of abs({tuning.objective.metric})"
    lines = [f"# Tuning the {tuning.mode} law's gains", "",
             f"{len(tuning.study.scenarios)} scenarios of {tuning.study.duration:g} s (case {tuning.study.case}); "
             f"objective: {objective}; constraints: "
             + (", ".join([f"never {f}" for f in tuning.flags] + [
                 f"{b.metric} in [{'-inf' if b.low is None else format(b.low, 'g')}, "
                 f"{'inf' if b.high is None else format(b.high, 'g')}]" for b in tuning.bounds]) or "none") + ". "
             f"CMA-ES, {len(history)} generations of {tuning.population} (seed {tuning.seed}), "
             f"{summary['evaluated'] * len(tuning.study.scenarios)} scenarios in {wall_time:.1f} s.", "",
             "| gains | " + " | ".join(g.key for g in tuning.gains) + f" | {objective} | meets the constraints |",
             "|---|" + "---|" * (len(tuning.gains) + 2)]
    for name, j in (("shipped", shipped), ("tuned", best)):
        lines.append(f"| {name} | " + " | ".join(f"{j.gains[g.key]:.4g}" for g in tuning.gains)
                     + f" | {j.objective:.4g} | {'yes' if j.feasible else 'no: ' + '; '.join(j.reasons)} |")
    lines += ["", "![objective per generation](objective.png)", "",
              f"Over the maps' {len(tuning.maps.scenarios)} scenarios, within 0.5 mm at the end without a trip: "
              f"shipped {within.get('before', 0)}, tuned {within.get('after', 0)} (before/summary.md, "
              "after/summary.md). The gains as a ROS parameter file: tuned.yaml (`run_system --params-file`, "
              "`ros2 run ... --ros-args --params-file`)."]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return summary


def main_tune(spec_path: str, out: pathlib.Path, client_options: tuple[int, str | None]) -> int:
    """study.py --tune: the command (exit 0, 2 for a bad spec, 3 when, for some law, no candidate met the
    constraints). Several laws: each into out/<law>/, and out/summary.md compares them."""
    import os

    from sc_study.study import METRICS, cluster_client
    from sc_study.tune_spec import load_tunings

    workers, scheduler = client_options
    started = time.monotonic()

    def show(generation: int, total: int, best: Judgement) -> None:
        state = f"{best.objective:.4g}" if best.feasible else "none meets the constraints yet"
        print(f"\rtune: generation {generation}/{total}, best {state}, {time.monotonic() - started:.0f} s   ",
              end="", file=sys.stderr, flush=True)

    try:
        tunings = load_tunings(spec_path, METRICS[:-2])
        results = []
        with cluster_client(workers, scheduler) as client:
            threads = max(1, (os.cpu_count() or 1) // workers) if workers else 0
            for tuning in tunings:
                law_out = out if len(tunings) == 1 else out / tuning.mode
                law_started = time.monotonic()
                shipped, best, history = search(tuning, client, threads, show)
                print(file=sys.stderr)
                within = map_gains(tuning, shipped, best, law_out, client, threads)
                results.append((tuning, shipped, best, history, law_out, time.monotonic() - law_started, within))
    except SpecError as error:
        print(f"study: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"study: --scheduler {scheduler}: {error}", file=sys.stderr)
        return 2
    infeasible = []
    for tuning, shipped, best, history, law_out, wall_time, within in results:
        summary = write_tuning(tuning, shipped, best, history, law_out, wall_time, within)
        described = ", ".join(f"{k} {v:.4g}" for k, v in best.gains.items())
        print(f"tune: {tuning.mode}: {summary['evaluated']} candidates x {summary['scenarios']} scenarios in "
              f"{wall_time:.1f} s; shipped {shipped.objective:.4g}, tuned {best.objective:.4g} ({described}): "
              f"{law_out / 'tuned.yaml'}")
        print(f"tune: {tuning.mode}: over the maps' {len(tuning.maps.scenarios)} scenarios within 0.5 mm: shipped "
              f"{within.get('before', 0)}, tuned {within.get('after', 0)}")
        if not best.feasible:
            infeasible.append(tuning.mode)
            print(f"tune: {tuning.mode}: NO candidate met the constraints; the best one: {'; '.join(best.reasons)}",
                  file=sys.stderr)
    if len(results) > 1:
        compare(results, out)
    return EXIT_INFEASIBLE if infeasible else 0


def compare(results: list, out: pathlib.Path) -> None:
    """out/summary.md: the laws side by side, each with its shipped and its tuned gains."""
    first = results[0][0]
    lines = [f"# Which law, which gains: {', '.join(r[0].mode for r in results)}", "",
             f"Each law tuned over the same {len(first.study.scenarios)} scenarios (objective: "
             f"{first.objective.aggregate} of abs({first.objective.metric})), and mapped over "
             f"{len(first.maps.scenarios)}.", "",
             f"| law | gains | objective, shipped | objective, tuned | meets the constraints | within 0.5 mm "
             f"(of {len(first.maps.scenarios)}), shipped | tuned |", "|---|---|---|---|---|---|---|"]
    for tuning, shipped, best, _, law_out, _, within in results:
        gains = ", ".join(f"{k.split('.', 1)[1]} {v:.4g}" for k, v in best.gains.items())
        lines.append(f"| [{tuning.mode}]({law_out.name}/summary.md) | {gains} | {shipped.objective:.4g} | "
                     f"{best.objective:.4g} | {'yes' if best.feasible else 'no: ' + '; '.join(best.reasons)} | "
                     f"{within.get('before', 0)} | {within.get('after', 0)} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
