"""study.py SPEC.yaml --out DIR: run a study's scenarios on the batch engine; a table of metrics per scenario.
(study.py --tune TUNE.yaml --out DIR: tune a law's gains over a study's scenarios: sc_study.tune.)

Writes DIR/scenarios.csv (one row per scenario: its varied values, then the metrics), DIR/summary.json
(the spec, the project's version, the counts, the wall time, the share of scenarios within 0.5 mm per
mode) and the one-page report DIR/summary.md with its maps (sc_study.maps). Metrics (sc_model.metrics,
the definitions `sc_bag analyze` and the controller's goal results use): final error [m], tracking RMS and
max [m], overshoot [%], rise and settling time [s], IAE and ISE of the crank-angle error, peak and RMS iq*
[A], the current ripple (standard deviation of i_q over the last second) [A], time in current saturation [s], final
beta_hat and gamma_hat, and flags for a run that tripped the drive, went non-finite or left the stroke.
A bad spec: one line naming the key, exit code 2, nothing written.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

from sc_study.batch import TRACE, simulate, times
from sc_study.maps import report
from sc_study.spec import SpecError, Study, base_values, load_study, scenario_setup, study_tables

CHUNK = 64  # scenarios per batch: traces of 64 x 3 s are ~18 MB
TOLERANCE = 0.5e-3  # [m] "within its promise": the paper's adaptive controller's final error
METRICS = ("final_error", "rms_tracking_error", "max_tracking_error", "overshoot_percent", "rise_time",
           "settling_time", "iae", "ise", "peak_iq_ref", "rms_iq_ref", "current_ripple", "saturation_time",
           "final_beta_hat", "final_gamma_hat", "tripped", "diverged")
COLUMN = {name: i for i, name in enumerate(TRACE)}


def scenario_metrics(t: np.ndarray, trace: np.ndarray, setup, goals=()) -> dict[str, float | bool]:
    """The metrics of one scenario's trace (rows: samples, columns: :data:`TRACE`), by sc_model.metrics (``goals``:
    the scenario's motion, a reciprocation's period for the stability metric)."""
    from sc_model.inverse_kinematics import slider_stroke
    from sc_model.metrics import (
        TrackingErrors,
        current_ripple,
        effort_metrics,
        error_envelope_growth,
        final_error,
        integral_errors,
        saturation_time,
        step_metrics,
        unstable,
    )

    x, desired = trace[:, COLUMN["slider_position"]], trace[:, COLUMN["desired_position"]]
    target = float(desired[-1])
    low, high = slider_stroke(setup.plant)
    finite = bool(np.all(np.isfinite(trace)))
    out: dict[str, float | bool] = {"final_error": final_error(x[-1], desired[-1])}
    tracking = TrackingErrors.of(x - desired, trace[:, COLUMN["iq_ref"]])
    out["rms_tracking_error"] = tracking.rms_tracking_error
    out["max_tracking_error"] = tracking.max_tracking_error
    if finite:
        out.update(step_metrics(t, x, target))
        out.update(integral_errors(t, trace[:, COLUMN["error"]]))
        out.update(effort_metrics(trace[:, COLUMN["iq_ref"]]))
    else:
        out.update(dict.fromkeys(("overshoot_percent", "rise_time", "settling_time", "iae", "ise", "peak_iq_ref",
                                  "rms_iq_ref"), math.nan))
    out["current_ripple"] = current_ripple(t, trace[:, COLUMN["i_q"]]) if finite else math.nan
    out["saturation_time"] = saturation_time(t, trace[:, COLUMN["iq_ref_unsaturated"]], setup.gains.current_limit)
    out["final_beta_hat"] = float(trace[-1, COLUMN["beta_hat"]])
    out["final_gamma_hat"] = float(trace[-1, COLUMN["gamma_hat"]])
    out["tripped"] = bool(np.any(trace[:, COLUMN["fault"]] != 0.0))
    out["diverged"] = not finite or bool(np.any((x < low) | (x > high)))
    crank_error = trace[:, COLUMN["error"]]
    out["error_envelope"], out["error_envelope_growth"] = error_envelope_growth(t, crank_error)
    period = goals[0].duration if goals and goals[0].profile == "reciprocate" else 0.0
    out["unstable"] = unstable(t, crank_error, out["diverged"], period)
    return out


def event_traces(scenarios: list, built: list, events, case: str, duration: float) -> np.ndarray:
    """The traces of scenarios that run with scripted ``events`` (sc_system.events): each on the reference loop, the
    events' setups made from the scenario's values as the events file gives them to a distributed run."""
    from sc_system.events import setups_at
    from sc_system.reference_loop import run_reference

    traces = []
    for scenario, (setup, goals) in zip(scenarios, built, strict=True):
        overrides: dict[str, dict] = {}
        for key, value in scenario.values.items():
            node, name = key.split(".", 1)
            overrides.setdefault(node, {})[name] = value
        controller = overrides.setdefault("controller", {})
        mode = controller.pop("mode", setup.gains.mode)
        controller["target_position"] = setup.target_position  # (a motion's: held where it starts)
        first, changes = setups_at(events, mode, case, overrides)
        trace = run_reference(first, duration, goals, None, changes)
        traces.append(np.column_stack([trace[column] for column in TRACE]))
    return np.array(traces)


def run_chunk(scenarios: list, case: str, duration: float, keys: tuple, threads: int = 0,
              built: list | None = None, events=()) -> list[dict]:
    """The rows of a chunk of scenarios (values and metrics): what a worker runs. ``threads`` > 0: the batch
    loop's threads in this process (a worker of a local cluster shares the machine with the others); ``built``:
    the scenarios' (setup, goals), when the caller has made them; ``events``: the study's scripted events (then
    each scenario runs on the reference loop: the batch engine keeps a scenario's parameters for the run)."""
    if threads > 0:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    if built is None:
        tables = study_tables()
        base = base_values(case, tables)
        built = [scenario_setup(s, case, tables, base) for s in scenarios]
    setups, goals = zip(*built, strict=True)
    traces = event_traces(scenarios, built, events, case, duration) if events else simulate(setups, duration, goals)
    t = times(setups[0].schedule, duration)
    return [{"scenario": s.index, **{k: s.values[k] for k in keys}, **scenario_metrics(t, trace, setup, goal)}
            for s, setup, goal, trace in zip(scenarios, setups, goals, traces, strict=True)]


def run_study(study: Study, progress=None, client=None, threads: int = 0, chunk: int = CHUNK) -> list[dict]:
    """Every scenario's values and metrics, in scenario order: in this process, or (``client``: a
    dask.distributed Client) chunk by chunk on the cluster's workers. ``progress(done, total)`` after each chunk.
    Every scenario's setting is checked here first (SpecError before anything runs)."""
    tables = study_tables()
    base = base_values(study.case, tables)
    built = [scenario_setup(scenario, study.case, tables, base) for scenario in study.scenarios]
    total, rows = len(study.scenarios), []
    starts = range(0, total, chunk)
    if client is None:  # in this process: the setups made here (a worker makes its own)
        for start in starts:
            rows += run_chunk(study.scenarios[start:start + chunk], study.case, study.duration, study.keys,
                              built=built[start:start + chunk], events=study.events)
            if progress is not None:
                progress(len(rows), total)
        return rows
    from distributed import as_completed

    chunks = [study.scenarios[start:start + chunk] for start in starts]
    futures = client.map(run_chunk, chunks, case=study.case, duration=study.duration, keys=study.keys,
                         threads=threads, events=study.events, pure=False)
    for future in as_completed(futures):
        rows += future.result()
        if progress is not None:
            progress(len(rows), total)
    return sorted(rows, key=lambda row: row["scenario"])


@contextlib.contextmanager
def cluster_client(workers: int, scheduler: str | None):
    """A dask.distributed Client (closed at the end): of a LocalCluster of ``workers`` processes (closed too), or
    of the running scheduler at ``scheduler`` (tcp://HOST:PORT); None for in-process."""
    if not workers and not scheduler:
        yield None
        return
    from distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client


def project_version() -> str:
    """The sc_study package's version, and the git commit of the checkout when there is one."""
    import subprocess
    from importlib.metadata import PackageNotFoundError, version

    try:
        text = version("sc_study")
    except PackageNotFoundError:
        text = "unknown"
    here = pathlib.Path(__file__).resolve().parent
    done = subprocess.run(["git", "-C", str(here), "describe", "--always", "--dirty"], capture_output=True,
                          text=True, check=False)
    return f"{text} ({done.stdout.strip()})" if done.returncode == 0 and done.stdout.strip() else text


def write_results(study: Study, rows: list[dict], out: pathlib.Path, wall_time: float) -> dict:
    """scenarios.csv and summary.json into ``out``; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    columns = ["scenario", *study.keys, *METRICS]
    with open(out / "scenarios.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    modes = sorted({str(r.get("controller.mode", "")) for r in rows})
    within = {}
    for mode in modes:
        members = [r for r in rows if str(r.get("controller.mode", "")) == mode]
        good = [r for r in members if not r["diverged"] and not r["tripped"] and abs(r["final_error"]) <= TOLERANCE]
        within[mode or "(one mode)"] = {"scenarios": len(members), "within_0.5_mm": len(good)}
    summary = {"spec": study.spec, "version": project_version(), "case": study.case, "duration": study.duration,
               "scenarios": len(rows), "varied": list(study.keys), "wall_time": wall_time,
               "scenarios_per_second": len(rows) / wall_time if wall_time > 0 else math.nan, "within": within,
               "diverged": sum(bool(r["diverged"]) for r in rows), "tripped": sum(bool(r["tripped"]) for r in rows)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def map_options(maps: str, map_axes: str | None, study: Study) -> tuple[tuple[str, ...], tuple[str, str] | None]:
    """--maps and --map-axes, checked against the metrics and the study's axes (SpecError)."""
    metrics = tuple(m for m in maps.split(",") if m)
    unknown = [m for m in metrics if m not in METRICS[:-2]]
    if unknown:
        raise SpecError(f"--maps: no metric {unknown[0]!r} (one of {', '.join(METRICS[:-2])})")
    if map_axes is None:
        return metrics, None
    axes = tuple(map_axes.split(","))
    if len(axes) != 2 or not all(a in study.keys and a != "controller.mode" for a in axes):
        raise SpecError(f"--map-axes {map_axes!r}: two of the study's numeric axes "
                        f"({', '.join(k for k in study.keys if k != 'controller.mode')})")
    return metrics, axes


def _progress_bar(started: float):
    def show(done: int, total: int) -> None:
        elapsed = time.monotonic() - started
        if elapsed > 2.0:  # a bar only for studies that take a while
            bar = "#" * int(30 * done / total)
            print(f"\rstudy: [{bar:<30}] {done}/{total} scenarios, {elapsed:.0f} s", end="", file=sys.stderr,
                  flush=True)
            if done == total:
                print(file=sys.stderr)
    return show


def main(argv: list[str] | None = None) -> int:
    """The command line (launch_scripts/study.py)."""
    from sc_runtime.cli import OneLineParser

    parser = OneLineParser(prog="study", description=__doc__.splitlines()[0])
    parser.add_argument("spec", nargs="?", help="the study's spec (YAML)")
    parser.add_argument("--tune", metavar="TUNE.yaml",
                        help="tune a law's gains over a study's scenarios instead (sc_study.tune; no SPEC then)")
    parser.add_argument("--out", required=True, help="directory for scenarios.csv and summary.json (--tune: "
                        "tuned.yaml, generations.csv, before/, after/, summary.md)")
    parser.add_argument("--maps", default="final_error,settling_time,peak_iq_ref", metavar="METRIC[,METRIC]",
                        help="the metrics mapped in the report (of: " + ", ".join(METRICS[:-2]) + ")")
    parser.add_argument("--map-axes", metavar="X,Y", help="the two axes of the maps (default: the first two numeric)")
    parser.add_argument("--verify", type=int, default=0, metavar="K",
                        help="run K random scenarios again as distributed lock-step runs and compare (needs ROS)")
    parser.add_argument("--workers", type=int, default=0,
                        help="run the chunks on a local Dask cluster of this many worker processes (0: in-process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the chunks on the running Dask scheduler at ADDRESS (tcp://HOST:8786)")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"study: --out {out} is a file, not a directory", file=sys.stderr)
        return 2
    if args.verify < 0:
        print("study: --verify K needs K >= 0", file=sys.stderr)
        return 2
    if args.workers < 0 or (args.workers and args.scheduler):
        print("study: --workers must be >= 0, and not given with --scheduler", file=sys.stderr)
        return 2
    if (args.spec is None) == (args.tune is None):
        print("study: give a study's SPEC, or --tune TUNE.yaml (one of them)", file=sys.stderr)
        return 2
    if args.tune is not None:
        from sc_study.tune import main_tune

        return main_tune(args.tune, out, (args.workers, args.scheduler))
    started = time.monotonic()
    try:
        study = load_study(args.spec)
        maps, map_axes = map_options(args.maps, args.map_axes, study)
        with cluster_client(args.workers, args.scheduler) as client:
            threads = max(1, (os.cpu_count() or 1) // args.workers) if args.workers else 0
            rows = run_study(study, _progress_bar(started), client, threads)
    except SpecError as error:
        print(f"study: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # the scheduler could not be reached
        print(f"study: --scheduler {args.scheduler}: {error}", file=sys.stderr)
        return 2
    summary = write_results(study, rows, out, time.monotonic() - started)
    report(rows, summary, out, map_axes, maps)
    print(f"study: {summary['scenarios']} scenarios of {study.duration:g} s in {summary['wall_time']:.1f} s "
          f"({summary['scenarios_per_second']:.0f} per second): {out / 'scenarios.csv'}")
    for mode, counts in summary["within"].items():
        print(f"  {mode}: {counts['within_0.5_mm']} of {counts['scenarios']} within 0.5 mm at the end")
    if args.verify:
        from sc_study.verify import markdown, verify

        checked = verify(study, rows, args.verify, out)
        summary["verify"] = checked
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
        with open(out / "summary.md", "a") as stream:
            stream.write("\n".join(markdown(checked)) + "\n")
        failed = [c["scenario"] for c in checked if not c["match"]]
        print(f"  verify: {len(checked) - len(failed)} of {len(checked)} scenarios equal on the distributed system"
              + (f"; NOT equal: {failed}" if failed else ""))
        if failed:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
