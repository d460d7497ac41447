"""Maps of a study: a metric over two of its axes, robust and adaptive side by side and where one beats the other,
and the one-page report (summary.md and its PNGs).

At a grid point with several random draws the map shows the worst one (the largest value; for the final
error the largest |error|): a promise holds at a point only if it holds for every draw. A run that never
settles (settling time NaN), diverged or tripped counts as the worst there is (drawn hatched).
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

TOLERANCE_MM = 0.5  # the contour drawn on the final-error maps
MAP_METRICS = {  # metric -> (label, scale to the label's unit)
    "final_error": ("|final error| [mm]", 1e3),
    "settling_time": ("settling time, 2 % band [s]", 1.0),
    "peak_iq_ref": ("peak |iq*| [A]", 1.0),
    "saturation_time": ("time in current saturation [s]", 1.0),
    "current_ripple": ("current ripple, std of i_q over the last second [A]", 1.0),
    "overshoot_percent": ("overshoot [%]", 1.0),
    "iae": ("IAE [rad s]", 1.0),
}


def numeric_axes(rows: list[dict], keys: tuple[str, ...]) -> list[str]:
    """The varied keys whose values are numbers and take more than one value (the maps' candidates)."""
    return [k for k in keys if k != "controller.mode" and all(isinstance(r[k], int | float) for r in rows)
            and len({r[k] for r in rows}) > 1]


def grid(rows: list[dict], x_key: str, y_key: str, metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x values, y values, worst value of ``metric`` at each (y, x)); inf where a run failed or never settled."""
    xs, ys = sorted({r[x_key] for r in rows}), sorted({r[y_key] for r in rows})
    values = np.full((len(ys), len(xs)), -np.inf)
    for r in rows:
        value = float(r[metric])
        value = abs(value) if metric == "final_error" else value
        if r["diverged"] or r["tripped"] or math.isnan(value):
            value = math.inf
        i, j = ys.index(r[y_key]), xs.index(r[x_key])
        values[i, j] = max(values[i, j], value)
    values[values == -np.inf] = np.nan  # no scenario at that point
    return np.array(xs, float), np.array(ys, float), values


def plot_map(rows: list[dict], x_key: str, y_key: str, metric: str, path: pathlib.Path) -> None:
    """The map of ``metric`` over (x_key, y_key): a panel per mode, and (two modes) where each one does better."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, scale = MAP_METRICS.get(metric, (metric, 1.0))
    modes = sorted({str(r.get("controller.mode", "")) for r in rows})
    panels = len(modes) + (1 if len(modes) == 2 else 0)
    fig, axes = plt.subplots(1, panels, figsize=(4.6 * panels, 4.2), squeeze=False)
    grids = {}
    finite_max = 0.0
    for mode in modes:
        xs, ys, values = grid([r for r in rows if str(r.get("controller.mode", "")) == mode], x_key, y_key, metric)
        grids[mode] = (xs, ys, values * scale)
        finite = values[np.isfinite(values)] * scale
        finite_max = max(finite_max, float(finite.max()) if finite.size else 0.0)
    if metric == "final_error":
        finite_max = min(finite_max, 10.0 * TOLERANCE_MM)  # the colours resolve the errors near the promise
    for ax, mode in zip(axes[0], modes, strict=False):
        xs, ys, values = grids[mode]
        shown = np.where(np.isinf(values), finite_max, np.minimum(values, finite_max))
        mesh = ax.pcolormesh(xs, ys, shown, shading="nearest", cmap="viridis", vmin=0.0, vmax=finite_max or 1.0)
        if np.isinf(values).any():
            ax.contourf(xs, ys, np.isinf(values).astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        if metric == "final_error" and len(xs) > 1 and len(ys) > 1:
            ax.contour(xs, ys, shown, levels=[TOLERANCE_MM], colors="white", linewidths=1.5)
        ax.set_title(f"{mode or 'scenarios'}: {label}", fontsize=9)
        ax.set_xlabel(x_key)
        ax.set_ylabel(y_key)
        fig.colorbar(mesh, ax=ax)
    if len(modes) == 2:
        ax = axes[0][2]
        (xs, ys, first), (_, _, second) = grids[modes[0]], grids[modes[1]]
        better = np.sign(np.nan_to_num(first, posinf=1e300) - np.nan_to_num(second, posinf=1e300))
        ax.pcolormesh(xs, ys, better, shading="nearest", cmap="coolwarm", vmin=-1.0, vmax=1.0)
        ax.set_title(f"blue: {modes[0]} lower, red: {modes[1]} lower", fontsize=9)
        if metric == "final_error" and len(xs) > 1 and len(ys) > 1:
            for values, style in ((first, "--"), (second, "-")):
                ax.contour(xs, ys, np.where(np.isinf(values), finite_max, values), levels=[TOLERANCE_MM],
                           colors="black", linestyles=style, linewidths=1.2)
        ax.set_xlabel(x_key)
        ax.set_ylabel(y_key)
    if metric == "final_error":
        fig.suptitle(f"{label}, colours capped at {finite_max:g} mm; contour at {TOLERANCE_MM} mm (worst over the "
                     "draws at each point)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def report(rows: list[dict], summary: dict, out: pathlib.Path, axes: tuple[str, str] | None = None,
           metrics: tuple[str, ...] = ("final_error", "settling_time", "peak_iq_ref")) -> list[pathlib.Path]:
    """The study's one-page report: out/summary.md and a map per metric (over ``axes``, else the first two
    numeric axes); returns the PNGs written (none when the study has fewer than two numeric axes)."""
    keys = tuple(summary["varied"])
    if axes is None:
        candidates = numeric_axes(rows, keys)
        axes = (candidates[0], candidates[1]) if len(candidates) >= 2 else None
    pngs = []
    if axes is not None:
        for metric in metrics:
            path = out / f"map_{metric}.png"
            plot_map(rows, axes[0], axes[1], metric, path)
            pngs.append(path)
    lines = [f"# Study: {summary['scenarios']} scenarios of {summary['duration']:g} s (case {summary['case']})", "",
             f"Varied: {', '.join(keys) or 'nothing'}. Produced by {summary['version']} in "
             f"{summary['wall_time']:.1f} s ({summary['scenarios_per_second']:.0f} scenarios per second).", "",
             "| mode | scenarios | within 0.5 mm at the end |", "|---|---|---|"]
    for mode, counts in summary["within"].items():
        lines.append(f"| {mode} | {counts['scenarios']} | {counts['within_0.5_mm']} "
                     f"({100 * counts['within_0.5_mm'] / max(counts['scenarios'], 1):.0f} %) |")
    lines += ["", f"Diverged or left the stroke: {summary['diverged']}; tripped the drive: {summary['tripped']}.", ""]
    for path in pngs:
        lines += [f"![{path.stem}]({path.name})", ""]
    lines.append("Every scenario's values and metrics: scenarios.csv; the spec: summary.json.")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return pngs
