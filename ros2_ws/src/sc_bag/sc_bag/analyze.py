"""sc_bag analyze BAG [BAG ...] --out DIR: metrics, the paper's four panels and overlays of runs.

Reads only topic data (/controller/state, /parameter_events), so a bag made by
``ros2 bag record`` of the same topics works too. Per run: final slider error, rise time
(10-90 %), settling time (2 % band), overshoot, IAE and ISE of the crank-angle error, peak
and RMS iq*, the time |S| stays below 1 % of |S(0)|, final beta_hat and gamma_hat. Writes
<run>.png (crank angle, S, slider position, iq* against time), case_<case>.png (runs of one
case overlaid), summary.json and summary.md. Bad input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
from dataclasses import dataclass, field

import numpy as np

from sc_bag.bag_reader import Bag, BagError
from sc_bag.metrics import effort_metrics, integral_errors, step_metrics, surface_settle_time

STATE_TOPIC = "/controller/state"
FIELDS = ("crank_angle", "target_crank_angle", "sliding_surface", "slider_position", "target_position", "error",
          "iq_ref", "iq_ref_unsaturated", "beta_hat", "gamma_hat")
CONTROLLER_PREFIXES = ("robust_", "adaptive_")


@dataclass
class Run:
    """The series of one run, from its /controller/state and /parameter_events."""

    name: str
    mode: str
    time: np.ndarray
    series: dict[str, np.ndarray]
    parameter_changes: list[tuple[float, str, str, object]] = field(default_factory=list)
    truncated: bool = False

    @property
    def case(self) -> str:
        """The case a run belongs to: its directory name without the controller prefix."""
        for prefix in CONTROLLER_PREFIXES:
            if self.name.startswith(prefix):
                return self.name[len(prefix):]
        return self.name


def _parameter_value(value) -> object:
    """rcl_interfaces/ParameterValue (decoded) -> a Python value."""
    return {1: value.bool_value, 2: value.integer_value, 3: value.double_value, 4: value.string_value}.get(
        value.type, None)


def load_run(path: str | pathlib.Path, recover: bool = False) -> Run:
    """Read the series of one bag; BagError when it cannot be read or lacks /controller/state."""
    bag = Bag(path, recover=recover)
    rows, modes, changes = [], [], []
    for topic, log_time, msg in bag.decoded([STATE_TOPIC, "/parameter_events"]):
        if topic == STATE_TOPIC:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            rows.append((stamp * 1e-9, *(getattr(msg, f) for f in FIELDS)))
            modes.append(msg.mode)
        else:
            for p in msg.changed_parameters:
                changes.append((log_time * 1e-9, msg.node, p.name, _parameter_value(p.value)))
    if not rows:
        raise BagError(f"{path}: no {STATE_TOPIC} messages (the analysis needs them)")
    data = np.array(rows, dtype=float)
    name = pathlib.Path(path).name if pathlib.Path(path).is_dir() else pathlib.Path(path).stem
    t0 = data[0, 0]
    changes = [(t - t0, node, pname, value) for t, node, pname, value in changes]
    return Run(name, modes[-1], data[:, 0] - t0, {f: data[:, i + 1] for i, f in enumerate(FIELDS)}, changes,
               bag.truncated)


def run_metrics(run: Run) -> dict[str, float | str | bool]:
    """The metrics users compare, for one run."""
    s = run.series
    target = float(s["target_position"][-1])
    out: dict[str, float | str | bool] = {"mode": run.mode, "case": run.case, "duration": float(run.time[-1]),
                                          "truncated": run.truncated}
    out["final_slider_position"] = float(s["slider_position"][-1])
    out["final_slider_error"] = float(s["slider_position"][-1] - target)
    out.update(step_metrics(run.time, s["slider_position"], target))
    out.update(integral_errors(run.time, s["error"]))
    out.update(effort_metrics(s["iq_ref"]))
    out["initial_sliding_surface"] = float(s["sliding_surface"][0])
    out["sliding_surface_settle_time"] = surface_settle_time(run.time, s["sliding_surface"])
    out["final_beta_hat"] = float(s["beta_hat"][-1])
    out["final_gamma_hat"] = float(s["gamma_hat"][-1])
    out["parameter_changes"] = len(run.parameter_changes)
    return out


PANELS = (("crank_angle", "crank angle θ [rad]", "target_crank_angle"),
          ("sliding_surface", "error function S [1/s]", None),
          ("slider_position", "slider position X [m]", "target_position"),
          ("iq_ref", "control effort iq* [A]", None))


def plot_runs(runs: list[Run], path: pathlib.Path, title: str) -> None:
    """The paper's four panels against time, one line per run, parameter changes marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for run in runs:
        label = f"{run.mode} ({run.name})" if len(runs) > 1 else run.mode
        for ax, (key, ylabel, ref) in zip(axes, PANELS, strict=True):
            ax.plot(run.time, run.series[key], label=label)
            if ref is not None and run is runs[0]:
                ax.plot(run.time, run.series[ref], "k--", linewidth=0.8, label="command")
            ax.set_ylabel(ylabel)
        for t, node, name, value in run.parameter_changes:
            for ax in axes:
                ax.axvline(t, color="tab:red", linewidth=0.8, alpha=0.6)
            axes[0].annotate(f"{node.strip('/')}.{name}={value}", (t, axes[0].get_ylim()[1]), fontsize=7,
                             rotation=90, va="top", ha="right", color="tab:red")
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


SUMMARY_COLUMNS = (("mode", "controller", "{}"), ("case", "case", "{}"),
                   ("final_slider_error", "final error [mm]", "{:+.3f}", 1e3),
                   ("rise_time", "rise [s]", "{:.3f}"), ("settling_time", "settling 2% [s]", "{:.3f}"),
                   ("overshoot_percent", "overshoot [%]", "{:.2f}"), ("iae", "IAE [rad s]", "{:.4f}"),
                   ("ise", "ISE [rad² s]", "{:.5f}"), ("peak_iq_ref", "peak iq* [A]", "{:.3f}"),
                   ("rms_iq_ref", "RMS iq* [A]", "{:.3f}"),
                   ("sliding_surface_settle_time", "abs(S) < 1% [s]", "{:.3f}"),
                   ("final_beta_hat", "final β̂", "{:.5f}"), ("final_gamma_hat", "final γ̂", "{:.4f}"))


def summary_markdown(metrics: dict[str, dict]) -> str:
    """The metrics of every run as a Markdown table."""
    head = "| run | " + " | ".join(c[1] for c in SUMMARY_COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(SUMMARY_COLUMNS) + 1)]
    for name, m in metrics.items():
        cells = []
        for key, _, fmt, *scale in SUMMARY_COLUMNS:
            value = m[key]
            if isinstance(value, float):
                value = value * scale[0] if scale else value
                cells.append("–" if math.isnan(value) else fmt.format(value))
            else:
                cells.append(fmt.format(value))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def analyze(paths: list[str], out: pathlib.Path, recover: bool = False) -> dict[str, dict]:
    """Analyse the bags; write the figures and summaries into ``out``; return the metrics per run."""
    runs = [load_run(p, recover) for p in paths]
    out.mkdir(parents=True, exist_ok=True)
    metrics = {}
    for run in runs:
        metrics[run.name] = run_metrics(run)
        plot_runs([run], out / f"{run.name}.png", f"{run.name}: {run.mode} controller, case {run.case}")
    cases: dict[str, list[Run]] = {}
    for run in runs:
        cases.setdefault(run.case, []).append(run)
    for case, members in cases.items():
        if len(members) > 1:
            plot_runs(members, out / f"case_{case}.png", f"case {case}: " + " vs ".join(r.mode for r in members))
    (out / "summary.json").write_text(json.dumps(metrics, indent=2))
    (out / "summary.md").write_text(summary_markdown(metrics) + "\n")
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sc_bag analyze", description=__doc__.splitlines()[0])
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag directories or .mcap files")
    parser.add_argument("--out", required=True, help="directory for the figures and summaries")
    parser.add_argument("--recover", action="store_true", help="read cut-short files up to where they end")
    args = parser.parse_args(argv)
    try:
        metrics = analyze(args.bags, pathlib.Path(args.out), args.recover)
    except BagError as error:
        print(f"analyze: {error}", file=sys.stderr)
        return 2
    print(summary_markdown(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
