"""What the network does to control: the shipped link studies and the delay margins (README, "What the network does").

    python scripts/link_study.py --out runs/link        (make link)

1. sc_study/config/link_latency.yaml on the batch engine: the 1.4 kg load, the step and the 1 Hz reciprocation,
   both laws with the paper's gains and a fast set, latency 0 .. 200 ms: for each, the largest latency at which it
   keeps its 0.5 mm promise (the step's |final error|, the reciprocation's RMS) and the smallest at which it loses
   stability (sc_model.metrics.unstable); latency.png.
2. sc_study/config/link_loss.yaml: command loss x an outage's length, both laws: loss_final_error.png (hatched: the
   drive's watchdog tripped), and where the promise holds.
3. The delay margin at the step's target of each law and gain set, predicted from the linearised loop
   (sc_study.delay_margin.predicted_margin) and measured by bisection on link.latency (measured_margins); and the
   latency-aware law's (controller.latency_compensation), the latency known and off by -50 % and +50 %.
Writes summary.md (the tables) and summary.json into --out and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

GAIN_SETS = {"paper": {"lambda_e": 10.0, "k_gain": 0.5}, "fast": {"lambda_e": 30.0, "k_gain": 5.0}}
PROMISE = 0.5e-3  # [m]
CONFIG = pathlib.Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "sc_study" / "config"


def _ms(value: float) -> str:
    if math.isinf(value):
        return "beyond the search"
    return "none" if math.isnan(value) else f"{value * 1e3:.1f}"


def latency_table(rows: list[dict]) -> list[dict]:
    """Per law, gain set and motion: the largest latency keeping the promise (every latency up to it keeps it), the
    smallest unstable one, the error at 0."""
    out = []
    for mode in ("robust", "adaptive"):
        for name, gains in GAIN_SETS.items():
            for profile in ("step", "reciprocate"):
                sel = sorted((r for r in rows if r["controller.mode"] == mode and r["motion.profile"] == profile
                              and r["controller.lambda_e"] == gains["lambda_e"]
                              and r["controller.k_gain"] == gains["k_gain"]), key=lambda r: r["link.latency"])
                key = "final_error" if profile == "step" else "rms_tracking_error"
                kept = math.nan
                for r in sel:
                    if abs(r[key]) > PROMISE or r["unstable"] or r["tripped"]:
                        break
                    kept = r["link.latency"]
                lost = next((r["link.latency"] for r in sel if r["unstable"]), math.inf)
                out.append({"law": mode, "gains": name, "motion": profile, "error_at_0": abs(sel[0][key]),
                            "promise_kept_up_to": kept, "unstable_from": lost})
    return out


def plot_latency(rows: list[dict], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, profile in zip(axes, ("step", "reciprocate"), strict=True):
        key = "final_error" if profile == "step" else "rms_tracking_error"
        for mode, style in (("robust", "--"), ("adaptive", "-")):
            for name, gains in GAIN_SETS.items():
                sel = sorted((r for r in rows if r["controller.mode"] == mode and r["motion.profile"] == profile
                              and r["controller.lambda_e"] == gains["lambda_e"]
                              and r["controller.k_gain"] == gains["k_gain"] and r["link.latency"] > 0),
                             key=lambda r: r["link.latency"])
                x = [r["link.latency"] * 1e3 for r in sel]
                y = [max(abs(r[key]) * 1e3, 1e-3) for r in sel]
                line, = ax.plot(x, y, style, label=f"{mode}, {name} gains")
                ax.plot([xi for xi, r in zip(x, sel, strict=True) if r["unstable"]],
                        [yi for yi, r in zip(y, sel, strict=True) if r["unstable"]], "x", color=line.get_color())
        ax.axhline(PROMISE * 1e3, color="grey", linewidth=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("link latency [ms]")
        ax.set_ylabel("|final error| [mm]" if profile == "step" else "RMS tracking error [mm]")
        ax.set_title(f"{profile} (1.4 kg load); x: unstable", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/link")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from sc_study.delay_margin import measured_margins, predicted_margin
    from sc_study.maps import plot_map
    from sc_study.spec import load_study
    from sc_study.study import run_study
    from sc_system.reference_loop import make_setup

    start = time.perf_counter()
    latency_rows = run_study(load_study(CONFIG / "link_latency.yaml"))
    table = latency_table(latency_rows)
    plot_latency(latency_rows, out / "latency.png")

    loss_study = load_study(CONFIG / "link_loss.yaml")
    loss_rows = run_study(loss_study)
    outage_start = loss_study.spec["fixed"]["link.outage_starts"][0]
    for row in loss_rows:  # the outage's length as a number the map can take [s]; a trip is the worst there is
        row["outage_length"] = round(row["link.outage_ends"][0] - outage_start, 4)
        if row["tripped"]:
            row["final_error"] = math.inf
    plot_map(loss_rows, "link.command_loss", "outage_length", "final_error", out / "loss_final_error.png")
    loss = {mode: {"promise_kept": sum(1 for r in loss_rows if r["controller.mode"] == mode
                                       and abs(r["final_error"]) <= PROMISE),
                   "tripped": sum(1 for r in loss_rows if r["controller.mode"] == mode and r["tripped"]),
                   "points": sum(1 for r in loss_rows if r["controller.mode"] == mode)}
            for mode in ("robust", "adaptive")}

    margin_setups = [(mode, name, make_setup(mode, "load", controller_overrides=gains))
                     for mode in ("robust", "adaptive") for name, gains in GAIN_SETS.items()]
    margin_setups.append(("cascade", "shipped", make_setup("cascade", "load")))
    measured = measured_margins([s for _, _, s in margin_setups])
    margins = [{"law": mode, "gains": name, "predicted": predicted_margin(setup).delay_margin,
                "crossover": predicted_margin(setup).crossover, "measured": m}
               for (mode, name, setup), m in zip(margin_setups, measured, strict=True)]
    # The latency-aware law (controller.latency_compensation): its margin when it knows the latency, and when the
    # latency it assumes is off by -50 % and +50 %.
    compensated = [(mode, name, scale, make_setup(mode, "load", controller_overrides={
        **gains, "latency_compensation": True, "latency_compensation_scale": scale}))
        for mode in ("robust", "adaptive") for name, gains in GAIN_SETS.items() for scale in (1.0, 0.5, 1.5)]
    compensated_margins = measured_margins([s for *_, s in compensated], high=1.0, grid=30)
    by_law = {(m["law"], m["gains"]): m for m in margins}
    for (mode, name, scale, _), margin in zip(compensated, compensated_margins, strict=True):
        by_law[(mode, name)][f"compensated_{scale:g}"] = margin
    elapsed = time.perf_counter() - start

    lines = ["# The controller's link: latency, losses, outages", "",
             f"{len(latency_rows)} + {len(loss_rows)} scenarios and the margins' bisection in {elapsed:.0f} s "
             "(scripts/link_study.py).", "",
             "## Latency: where each law keeps its 0.5 mm promise, where it loses stability (1.4 kg load)", "",
             "| law | gains | motion | error at 0 [mm] | promise kept up to [ms] | unstable from [ms] |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {t['law']} | {t['gains']} | {t['motion']} | {t['error_at_0'] * 1e3:.2f} | "
              f"{_ms(t['promise_kept_up_to'])} | {_ms(t['unstable_from'])} |" for t in table]
    lines += ["", "## The delay margin at the step's target: predicted (linearised loop) and measured (bisection)",
              "", "| law | gains | predicted [ms] | crossover [rad/s] | measured [ms] |", "|---|---|---|---|---|"]
    lines += [f"| {m['law']} | {m['gains']} | {_ms(m['predicted'])} | {m['crossover']:.1f} | {_ms(m['measured'])} |"
              for m in margins]
    lines += ["", "## The latency-aware law (latency_compensation): its measured delay margin", "",
              "| law | gains | without [ms] | with, the latency known [ms] | assumed -50 % [ms] | assumed +50 % [ms] |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {m['law']} | {m['gains']} | {_ms(m['measured'])} | {_ms(m['compensated_1'])} | "
              f"{_ms(m['compensated_0.5'])} | {_ms(m['compensated_1.5'])} |" for m in margins if "compensated_1" in m]
    lines += ["", "## Command loss x outage length (the step, paper's gains)", ""]
    lines += [f"- {mode}: the promise kept at {v['promise_kept']} of {v['points']} points, the drive's watchdog "
              f"tripped at {v['tripped']}" for mode, v in loss.items()]
    lines += ["", "![latency](latency.png)", "", "![loss](loss_final_error.png)", ""]
    (out / "summary.md").write_text("\n".join(lines))
    (out / "summary.json").write_text(json.dumps({"latency": table, "margins": margins, "loss": loss,
                                                  "seconds": elapsed}, indent=2, default=str))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
