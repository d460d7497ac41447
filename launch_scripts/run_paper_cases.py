#!/usr/bin/env python3
"""Run the paper's six cases (robust and adaptive x nominal, load, load_disturbance) as recorded runs.

Each case is one recorded lock-step run of the launcher (sc_launch.run; composed: the same bits as one process
per node) into OUT/<controller>_<case>/ (a rosbag2 directory); the controllers and the cases are those of
their YAML (sc_launch.names). Then ``sc_bag analyze`` of the six bags
writes the report into OUT/report/ (metrics, the paper's four panels per run, robust-vs-adaptive overlays per case)
and the summary table is printed.
"""

from __future__ import annotations

import json
import pathlib
import sys
import time

import sc_launch
from sc_launch import names


def table(rows: list[dict]) -> str:
    """The summary table in Markdown."""
    lines = ["| controller | case | final X [m] | final error [mm] | final S [1/s] | peak abs(iq*) [A] | "
             "real-time factor | result |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['controller']} | {r['case']} | {r['final_slider_position']:.5f} | "
                     f"{r['final_error_mm']:+.3f} | {r['final_sliding_surface']:+.4f} | "
                     f"{r['peak_iq_ref']:.3f} | {r['real_time_factor']:.2f} | {r['result']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from sc_runtime.cli import OneLineParser

    parser = OneLineParser(prog="run_paper_cases", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/paper")
    parser.add_argument("--duration", type=float, default=3.0)
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    rows, failed = [], False
    cases = [(c, k) for k in names.cases() for c in names.controllers()]
    for i, (controller, case) in enumerate(cases, 1):
        print(f"[{i}/{len(cases)}] {controller} / {case}: running {args.duration:g} s ...", flush=True)
        start = time.monotonic()
        try:
            result = sc_launch.run(controller=controller, case=case, duration=args.duration,
                                   out=str(out / f"{controller}_{case}"), deployment="composed", overwrite=True)
        except sc_launch.BadArgumentError as error:
            print(f"run_paper_cases: {error}", file=sys.stderr)
            return 2
        ctrl = result.reports.get("position_controller_node", {}).get("metrics", {})
        plant = result.reports.get("plant_node", {}).get("metrics", {})
        failed |= not result.ok
        row = {"controller": controller, "case": case,
               "final_slider_position": ctrl.get("final_slider_position", float("nan")),
               "final_error_mm": ctrl.get("final_error", float("nan")) * 1e3,
               "final_sliding_surface": ctrl.get("final_sliding_surface", float("nan")),
               "peak_iq_ref": ctrl.get("peak_iq_ref", float("nan")),
               "real_time_factor": plant.get("real_time_factor", float("nan")),
               "result": "ok" if result.ok else "FAILED: " + "; ".join(result.failures)}
        rows.append(row)
        print(f"      error {row['final_error_mm']:+.3f} mm, peak |iq*| {row['peak_iq_ref']:.2f} A, "
              f"{time.monotonic() - start:.1f} s, {row['result']}", flush=True)
    text = table(rows)
    (out / "runs.md").write_text(text + "\n")
    (out / "runs.json").write_text(json.dumps(rows, indent=2))
    print("\n" + text)
    if failed:
        return 1
    from sc_bag.analyze import analyze, summary_markdown
    from sc_bag.verify import verify_bag

    for c, k in cases:
        verify_bag(out / f"{c}_{k}")
    print(f"\nthe {len(cases)} bags verified: rosbags and mcap_ros2 read the counts of metadata.yaml "
          "and decode the same values")

    print(f"\nanalysing the bags into {out / 'report'} ...", flush=True)
    metrics = analyze([str(out / f"{c}_{k}") for c, k in cases], out / "report")
    print("\n" + summary_markdown(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
