"""sc_bag analyze BAG [BAG ...] --out DIR: metrics, the paper's four panels and overlays of runs.

Reads only topic data (/controller/state, /parameter_events, /drive/state, /diagnostics) and the
bag's metadata, so a bag made by ``ros2 bag record`` of the same topics works too. Per run
(sc_model.metrics): final error, rise time (10-90 %), settling time (2 % band), overshoot, IAE and
ISE of the crank-angle error, peak and RMS iq*, the time |S| stays below 1 % of |S(0)|, final
beta_hat and gamma_hat. Writes <run>.png (crank angle, S, slider position, iq* against time),
case_<case>.png (runs of one case overlaid), summary.json and summary.md. Labels: the case and the
starting controller from the bag's metadata (custom_data: what run_system recorded,
sc_bag.run_metadata) when it has them, else from the recorded data: the controller from
/controller/state's mode, the case from the plant's recorded load_mass and external_force (named
after the paper's case they match), else from the directory's name; a change of mode during the
run is shown as one. Fault intervals (the power stage's from /drive/state, the FOC's watchdog from
/diagnostics) are shaded on every figure and listed in summary.md; a bag cut short is flagged there
beside its figures. A run with MoveSlider goals (sc_bag.goals): the desired and measured X, the
tracking error in a fifth panel, each goal's start and end marked, per-goal metrics in
summary.json ("goals") and summary.md. Scripted events (run_system --events): their parameter changes are marked
as every change on /parameter_events is, the link's outages (theirs and --param link.outage_*, from the bag's
metadata) shaded grey and in summary.json ("outages"). Bad input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
from dataclasses import dataclass, field

import numpy as np
from sc_model.metrics import effort_metrics, final_error, integral_errors, step_metrics, surface_settle_time
from sc_runtime.cli import OneLineParser, fail
from sc_runtime.diagnostics import CASE_KEYS

from sc_bag.bag_reader import Bag, BagError
from sc_bag.goals import GoalSpan, goal_metrics, goals_markdown, read_goals
from sc_bag.run_metadata import run_outages, run_parameters

STATE_TOPIC = "/controller/state"
DRIVE_TOPIC = "/drive/state"
DIAGNOSTICS_TOPIC = "/diagnostics"
CASE_PARAMETERS = tuple(CASE_KEYS)  # what makes a case: the plant's uncertainties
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
    faults: list[tuple[float, float | None, str, str]] = field(default_factory=list)  # (from, to, node, reason)
    mode_changes: list[tuple[float, str]] = field(default_factory=list)  # (time [s], the new mode)
    plant_values: dict[str, float] = field(default_factory=dict)  # the plant's recorded case parameters
    goals: list[GoalSpan] = field(default_factory=list)  # the MoveSlider goals that moved the slider
    recorded_case: str | None = None  # the case the bag's metadata gives (recorded_case())
    outages: list[tuple[float, float]] = field(default_factory=list)  # the link's outages (from, to) [s]

    @property
    def case(self) -> str:
        """The case of the run: the one its bag's metadata gives; else named after the paper's case its recorded
        load and force match, or those values; without them, the directory's name without the controller prefix."""
        if self.recorded_case:
            return self.recorded_case
        if set(CASE_PARAMETERS) <= set(self.plant_values):
            return case_name(self.plant_values)
        for prefix in CONTROLLER_PREFIXES:
            if self.name.startswith(prefix):
                return self.name[len(prefix):]
        return self.name

    @property
    def controller(self) -> str:
        """The controller's mode, with every change during the run: "robust -> adaptive at 1.200 s"."""
        return " -> ".join([self.mode] + [f"{mode} at {t:.3f} s" for t, mode in self.mode_changes])


def paper_cases() -> dict[str, dict]:
    """The paper's cases (sc_plant's config/cases.yaml, when that package is installed), else none."""
    try:
        import yaml
        from ament_index_python.packages import get_package_share_directory

        path = pathlib.Path(get_package_share_directory("sc_plant")) / "config" / "cases.yaml"
        return {name: dict(values) for name, values in yaml.safe_load(path.read_text()).items()}
    except (ImportError, LookupError, OSError, ValueError):
        return {}


def case_name(values: dict[str, float]) -> str:
    """The paper's case whose parameters (CASE_PARAMETERS) ``values`` are, or those values."""
    for name, case in paper_cases().items():
        if all(abs(float(case.get(p, 0.0)) - values[p]) < 1e-12 for p in CASE_PARAMETERS):
            return name
    return ", ".join(f"{p}={values[p]:g}" for p in CASE_PARAMETERS)


def recorded_case(metadata: dict[str, str]) -> str | None:
    """The case a bag's metadata gives (None: it gives none): its ``case``, or, where the run's parameters set
    one of the plant's CASE_PARAMETERS, the case those make (``--case nominal --param plant.load_mass=1.4`` is the
    load case)."""
    case = metadata.get("case")
    if not case:
        return None
    plant = run_parameters(metadata).get("plant_node", {})
    try:
        changed = {p: float(plant[p]) for p in CASE_PARAMETERS if p in plant}
    except (TypeError, ValueError):
        return case
    if not changed:
        return case
    values = paper_cases().get(case)
    if values is None:
        return f"{case}, " + ", ".join(f"{p}={v:g}" for p, v in changed.items())
    return case_name({**{p: float(values.get(p, 0.0)) for p in CASE_PARAMETERS}, **changed})


def _parameter_value(value) -> object:
    """rcl_interfaces/ParameterValue (decoded) -> a Python value."""
    return {1: value.bool_value, 2: value.integer_value, 3: value.double_value, 4: value.string_value}.get(
        value.type, None)


def _level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def _intervals(events: list[tuple[float, bool, str]], node: str) -> list[tuple[float, float | None, str, str]]:
    """(time, faulted, reason) in time order -> the fault intervals (from, to or None while it lasts, node, reason)."""
    out, start, reason = [], None, ""
    for t, faulted, why in events:
        if faulted and start is None:
            start, reason = t, why
        elif not faulted and start is not None:
            out.append((start, t, node, reason))
            start = None
    if start is not None:
        out.append((start, None, node, reason))
    return out


def _case_from_status(reported: dict[str, str], changed: set[str]) -> dict[str, float]:
    """The case parameters in the plant's first recorded status (sc_runtime.diagnostics.CASE_KEYS), none when one
    is missing or in ``changed`` (set during the run before that status: it shows the new value)."""
    values = {}
    for name, key in CASE_KEYS.items():
        try:
            values[name] = float(reported[key])
        except (KeyError, ValueError):
            return {}
    return {} if changed & set(values) else values


def load_run(path: str | pathlib.Path, recover: bool = False, namespace: str | None = None) -> Run:
    """Read the series of one bag (of the axis in ``namespace``, None: the bag's only one); BagError when
    it cannot be read or lacks /controller/state."""
    from sc_runtime.cdr import CdrError, decode_drive_fault

    bag = Bag(path, recover=recover, namespace=namespace)
    prefix = bag.namespace.rstrip("/")  # the axis's nodes: /diagnostics and /parameter_events hold every axis's
    plant_node = f"{prefix}/plant_node"
    foc_status = f"{prefix}/foc_node".lstrip("/")  # a DiagnosticStatus names its node without the leading slash
    plant_status = plant_node.lstrip("/")
    rows, modes, changes, plant_values, diagnostics = [], [], [], {}, {}
    plant_reported: dict[str, str] = {}  # the plant's first status, at plant_reported_at [ns of the bag's log time]
    plant_reported_at = 0
    for topic, log_time, msg in bag.decoded([STATE_TOPIC, "/parameter_events", DIAGNOSTICS_TOPIC]):
        if topic == STATE_TOPIC:
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            rows.append((stamp * 1e-9, *(getattr(msg, f) for f in FIELDS)))
            modes.append(msg.mode)
        elif topic == DIAGNOSTICS_TOPIC:
            stamp = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) * 1e-9
            for status in msg.status:
                if status.name.split(":")[0].strip() == foc_status:  # the FOC's watchdog (its own fault)
                    diagnostics.setdefault(status.name.split(":")[0], []).append(
                        (stamp, _level(status) == 2, status.message))
                elif status.name == plant_status and not plant_reported:
                    plant_reported, plant_reported_at = {kv.key: kv.value for kv in status.values}, log_time
        else:
            if not msg.node.startswith(f"{prefix}/") or msg.node.count("/") != prefix.count("/") + 1:
                continue  # another axis's node
            if msg.node == plant_node:  # the plant's declarations: the case it runs
                plant_values.update({p.name: float(_parameter_value(p.value)) for p in msg.new_parameters
                                     if p.name in CASE_PARAMETERS})
            for p in msg.changed_parameters:
                changes.append((log_time * 1e-9, msg.node, p.name, _parameter_value(p.value)))
    if not rows:
        raise BagError(f"{path}: no {STATE_TOPIC} messages (the analysis needs them)")
    if not set(CASE_PARAMETERS) <= set(plant_values):
        changed_before = {name for t, node, name, _ in changes if node == plant_node and t <= plant_reported_at * 1e-9}
        plant_values.update(_case_from_status(plant_reported, changed_before))
    drive_events = []
    last = 0
    for m in bag.raw([DRIVE_TOPIC]):  # the power stage's fault code in every sample: its transitions
        try:
            code, reason = decode_drive_fault(m.data)
        except (CdrError, ValueError):
            continue
        if code != last:
            drive_events.append((m.log_time * 1e-9, code != 0, reason))
            last = code
    data = np.array(rows, dtype=float)
    name = pathlib.Path(path).name if pathlib.Path(path).is_dir() else pathlib.Path(path).stem
    t0 = data[0, 0]
    changes = [(t - t0, node, pname, value) for t, node, pname, value in changes]
    faults = _intervals([(t - t0, f, r) for t, f, r in drive_events], "plant_node: power stage")
    for node, events in diagnostics.items():
        faults += _intervals([(t - t0, f, r) for t, f, r in sorted(events, key=lambda e: e[0])], node)
    mode_changes = [(float(data[i, 0] - t0), modes[i]) for i in range(1, len(modes)) if modes[i] != modes[i - 1]]
    started = bag.custom_data.get("controller") or modes[0]  # the controller the run was started with
    if started != modes[0]:  # not the first sample's: a change before it
        mode_changes.insert(0, (0.0, modes[0]))
    goals = read_goals(bag, t0)
    outages = [(start - t0, end - t0) for start, end in run_outages(bag.custom_data)]
    return Run(name, started, data[:, 0] - t0, {f: data[:, i + 1] for i, f in enumerate(FIELDS)}, changes,
               bag.truncated, sorted(faults), mode_changes, plant_values, goals, recorded_case(bag.custom_data),
               outages)


def run_metrics(run: Run) -> dict[str, float | str | bool]:
    """The metrics users compare, for one run."""
    s = run.series
    target = float(s["target_position"][-1])
    out: dict[str, float | str | bool] = {"mode": run.controller, "case": run.case, "duration": float(run.time[-1]),
                                          "truncated": run.truncated,
                                          "faults": [{"from": a, "to": b, "node": node, "reason": reason}
                                                     for a, b, node, reason in run.faults]}
    out["final_slider_position"] = float(s["slider_position"][-1])
    out["final_error"] = final_error(s["slider_position"][-1], s["target_position"][-1])
    out.update(step_metrics(run.time, s["slider_position"], target))
    out.update(integral_errors(run.time, s["error"]))
    out.update(effort_metrics(s["iq_ref"]))
    out["initial_sliding_surface"] = float(s["sliding_surface"][0])
    out["sliding_surface_settle_time"] = surface_settle_time(run.time, s["sliding_surface"])
    out["final_beta_hat"] = float(s["beta_hat"][-1])
    out["final_gamma_hat"] = float(s["gamma_hat"][-1])
    out["parameter_changes"] = len(run.parameter_changes)
    out["goals"] = [goal_metrics(goal, run.time, s) for goal in run.goals]
    out["outages"] = [{"from": start, "to": end} for start, end in run.outages]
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

    tracking = any(run.goals for run in runs)  # a fifth panel: the tracking error X - X_d
    fig, axes = plt.subplots(5 if tracking else 4, 1, figsize=(8, 12 if tracking else 10), sharex=True)
    for run in runs:
        label = f"{run.controller} ({run.name})" if len(runs) > 1 else run.controller
        for ax, (key, ylabel, ref) in zip(axes, PANELS, strict=False):
            ax.plot(run.time, run.series[key], label=label)
            if ref is not None and run is runs[0]:
                ax.plot(run.time, run.series[ref], "k--", linewidth=0.8, label="desired" if run.goals else "command")
            ax.set_ylabel(ylabel)
        if tracking:
            axes[4].plot(run.time, (run.series["slider_position"] - run.series["target_position"]) * 1e3, label=label)
            axes[4].set_ylabel("tracking error X - X_d [mm]")
        for number, goal in enumerate(run.goals, 1):  # each goal from its first to its last sample
            for ax in axes:
                ax.axvline(goal.start, color="tab:green", linewidth=0.8, linestyle="--")
                ax.axvline(goal.end, color="tab:gray", linewidth=0.8, linestyle="--")
            axes[2].annotate(f"goal {number} ({goal.status})", (goal.start, axes[2].get_ylim()[1]), fontsize=7,
                             rotation=90, va="top", ha="right", color="tab:green")
        for t, node, name, value in run.parameter_changes:
            for ax in axes:
                ax.axvline(t, color="tab:red", linewidth=0.8, alpha=0.6)
            axes[0].annotate(f"{node.strip('/')}.{name}={value}", (t, axes[0].get_ylim()[1]), fontsize=7,
                             rotation=90, va="top", ha="right", color="tab:red")
        for t, mode in run.mode_changes:
            for ax in axes:
                ax.axvline(t, color="tab:purple", linewidth=1.0, linestyle=":")
            axes[1].annotate(f"mode -> {mode}", (t, axes[1].get_ylim()[1]), fontsize=7, rotation=90, va="top",
                             ha="right", color="tab:purple")
        for start, end in run.outages:  # the controller's link lost in both directions
            for ax in axes:
                ax.axvspan(start, end, color="tab:gray", alpha=0.35, linewidth=0)
            axes[2].annotate(f"link outage {1e3 * (end - start):g} ms", (start, axes[2].get_ylim()[0]), fontsize=7,
                             rotation=90, va="bottom", ha="right", color="tab:gray")
        for start, end, node, _ in run.faults:  # shaded where the drive was tripped
            for ax in axes:
                ax.axvspan(start, run.time[-1] if end is None else end, color="tab:orange", alpha=0.25, linewidth=0)
            axes[3].annotate(f"{node.split(':')[0]}: fault", (start, axes[3].get_ylim()[0]), fontsize=7,
                             rotation=90, va="bottom", ha="left", color="tab:orange")
        if run.truncated:
            axes[0].annotate(f"the bag is cut short at {run.time[-1]:.3f} s", (0.5, 0.5), xycoords="axes fraction",
                             ha="center", color="tab:red", fontsize=10)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


SUMMARY_COLUMNS = (("mode", "controller", "{}"), ("case", "case", "{}"),
                   ("final_error", "final error [mm]", "{:+.3f}", 1e3),
                   ("rise_time", "rise [s]", "{:.3f}"), ("settling_time", "settling 2% [s]", "{:.3f}"),
                   ("overshoot_percent", "overshoot [%]", "{:.2f}"), ("iae", "IAE [rad s]", "{:.4f}"),
                   ("ise", "ISE [rad² s]", "{:.5f}"), ("peak_iq_ref", "peak iq* [A]", "{:.3f}"),
                   ("rms_iq_ref", "RMS iq* [A]", "{:.3f}"),
                   ("sliding_surface_settle_time", "abs(S) < 1% [s]", "{:.3f}"),
                   ("final_beta_hat", "final β̂", "{:.5f}"), ("final_gamma_hat", "final γ̂", "{:.4f}"))


def summary_markdown(metrics: dict[str, dict]) -> str:
    """The metrics of every run as a Markdown table; then the faults of every run and the bags cut short."""
    head = "| run | " + " | ".join(c[1] for c in SUMMARY_COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(SUMMARY_COLUMNS) + 1)]
    notes = []
    for name, m in metrics.items():
        if m.get("truncated"):
            notes.append(f"- **{name}: the bag is cut short** at {m['duration']:.3f} s: its figures and metrics end "
                         f"there (final error, settling: of the last recorded sample, not of the run).")
        for fault in m.get("faults", []):
            until = "the end of the bag" if fault["to"] is None else f"{fault['to']:.4f} s"
            notes.append(f"- {name}: **{fault['node']} tripped** from {fault['from']:.4f} s to {until}: "
                         f"{fault['reason']}")
        cells = []
        for key, _, fmt, *scale in SUMMARY_COLUMNS:
            value = m[key]
            if isinstance(value, float):
                value = value * scale[0] if scale else value
                cells.append("–" if math.isnan(value) else fmt.format(value))
            else:
                cells.append(fmt.format(value))
        flag = " (cut short)" if m.get("truncated") else ""
        flag += f" ({len(m['faults'])} fault{'s' if len(m['faults']) > 1 else ''})" if m.get("faults") else ""
        lines.append(f"| {name}{flag} | " + " | ".join(cells) + " |")
    for name, m in metrics.items():
        notes += goals_markdown(name, m.get("goals", []))
    return "\n".join(lines + ([""] + notes if notes else []))


def analyze(paths: list[str], out: pathlib.Path, recover: bool = False,
            namespace: str | None = None) -> dict[str, dict]:
    """Analyse the bags; write the figures and summaries into ``out``; return the metrics per run."""
    runs = [load_run(p, recover, namespace) for p in paths]
    out.mkdir(parents=True, exist_ok=True)
    metrics = {}
    for run in runs:
        metrics[run.name] = run_metrics(run)
        plot_runs([run], out / f"{run.name}.png", f"{run.name}: {run.controller} controller, case {run.case}")
    cases: dict[str, list[Run]] = {}
    for run in runs:
        cases.setdefault(run.case, []).append(run)
    for case, members in cases.items():
        if len(members) > 1:
            plot_runs(members, out / f"case_{case}.png", f"case {case}: " + " vs ".join(r.controller for r in members))
    (out / "summary.json").write_text(json.dumps(metrics, indent=2))
    (out / "summary.md").write_text(summary_markdown(metrics) + "\n")
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="sc_bag analyze", description=__doc__.splitlines()[0])
    parser.add_argument("bags", nargs="+", metavar="BAG", help="bag directories or .mcap files")
    parser.add_argument("--out", required=True, help="directory for the figures and summaries")
    parser.add_argument("--recover", action="store_true", help="read cut-short files up to where they end")
    parser.add_argument("--namespace", help="the axis to analyse in bags that hold several (e.g. /axis1)")
    args = parser.parse_args(argv)
    if pathlib.Path(args.out).exists() and not pathlib.Path(args.out).is_dir():
        fail("analyze", f"--out {args.out} is a file, not a directory")
    try:
        metrics = analyze(args.bags, pathlib.Path(args.out), args.recover, args.namespace)
    except BagError as error:
        print(f"analyze: {error}", file=sys.stderr)
        return 2
    print(summary_markdown(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
