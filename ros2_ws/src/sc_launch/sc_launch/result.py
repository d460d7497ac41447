"""What a run produced (:class:`RunResult`), its exit code, its record ``run.json`` and its one-screen
summary."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sc_launch.options import RunOptions

EXIT_OK, EXIT_FAILED, EXIT_BAD_ARGUMENT, EXIT_TRIPPED, EXIT_NOT_REAL_TIME = 0, 1, 2, 3, 4
# A real-time run that did more than MISSED_SHARE_LIMIT of its periods more than a period after their deadline, or
# ended more than BEHIND_LIMIT [s] behind its clock, was not a real-time run, whatever its final error.
MISSED_SHARE_LIMIT = 0.01
BEHIND_LIMIT = 0.05


def cpu_per_period(plant: dict[str, float]) -> dict[str, float] | None:
    """The CPU of the plant's process per period [s] from its report, and its parts: the loop's polling toward the
    deadlines, the period's work (the rest), of which the loop thread's and the middleware's threads'; None without
    those figures (a report from before the first message)."""
    if not {"steps", "cpu_time", "polling_time", "loop_cpu_time"} <= plant.keys():
        return None
    steps = max(plant["steps"], 1.0)
    cpu, polling, loop = (plant[key] / steps for key in ("cpu_time", "polling_time", "loop_cpu_time"))
    return {"cpu": cpu, "polling": polling, "work": cpu - polling, "loop_work": loop - polling,
            "middleware_threads": cpu - loop}


@dataclass
class RunResult:
    """What a run produced: the nodes' reports, exit codes, failures and the drive's trips; ``wall_time`` [s]
    of the whole run."""

    reports: dict[str, dict] = field(default_factory=dict)
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    wall_time: float = 0.0
    goals: list[dict] = field(default_factory=list)  # --goals: each goal and its result (goals.goal_outcomes)
    phases: dict[str, float] = field(default_factory=dict)  # the run's phases: when each ended [s from the start]
    controller: str = ""  # the law of the run (--controller, unless --params-file or --param set the mode)
    twin: dict[str, float] = field(default_factory=dict)  # real time: its lock-step twin's end (sc_launch.twin)

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def trips(self) -> list[str]:
        """Every trip or watchdog of the run: "<node> at <t> s: <reason>"."""
        return [f"{node} at {line}" for node, report in self.reports.items() for line in report.get("faults", [])]

    @property
    def not_real_time(self) -> str | None:
        """Why a real-time run was not one (its periods too often late, or its end too far behind its clock), or
        None (a lock-step run, or a real-time run that held)."""
        plant = self.reports.get("plant_node", {}).get("metrics", {})
        if "missed_deadlines" not in plant:
            return None
        share = plant["missed_deadlines"] / max(plant["steps"], 1.0)
        behind = plant.get("final_lateness", 0.0)
        reasons = []
        if share > MISSED_SHARE_LIMIT:
            reasons.append(f"{100 * share:.1f} % of the periods more than a period late (limit "
                           f"{100 * MISSED_SHARE_LIMIT:g} %; {plant['missed_deadlines_in_stalls']:.0f} of "
                           f"{plant['missed_deadlines']:.0f} after stalls of the process)")
        if behind > BEHIND_LIMIT:
            reasons.append(f"ended {behind:.3f} s behind its clock (limit {BEHIND_LIMIT:g} s)")
        return "; ".join(reasons) or None

    @property
    def exit_code(self) -> int:
        """0 ok, 1 a node failed, 4 a real-time run that did not hold real time (:attr:`not_real_time`), 3 the run
        went through but the drive tripped or a watchdog fired."""
        if self.failures:
            return EXIT_FAILED
        if self.not_real_time:
            return EXIT_NOT_REAL_TIME
        return EXIT_TRIPPED if self.trips else EXIT_OK


def write_run_json(path: pathlib.Path, options: RunOptions, params: dict, result: RunResult) -> None:
    """The run's record: its options, every node's parameters, the reports, exit codes, failures, trips and
    goals."""
    path.write_text(json.dumps(
        {"args": dataclasses.asdict(options), "parameters": params, "reports": result.reports,
         "exit_codes": result.exit_codes, "failures": result.failures, "trips": result.trips,
         "wall_time": result.wall_time, "goals": result.goals, "not_real_time": result.not_real_time,
         "phases": result.phases, "lockstep_twin": result.twin},
        indent=2, default=str))


def summary(options: RunOptions, result: RunResult) -> str:
    """The one-screen summary of a run."""
    plant = result.reports.get("plant_node", {}).get("metrics", {})
    ctrl = result.reports.get("position_controller_node", {}).get("metrics", {})
    lines = [f"run: {result.controller or options.controller} controller, case {options.case}, {options.mode}, "
             f"{options.deployment}, ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}"]
    if "final_slider_position" in ctrl:
        lines.append(f"  final slider position  {ctrl['final_slider_position']:.5f} m "
                     f"(error {ctrl['final_error'] * 1e3:+.3f} mm)")
        lines.append(f"  final S                {ctrl['final_sliding_surface']:+.4f} 1/s")
        lines.append(f"  peak |iq*|             {ctrl['peak_iq_ref']:.3f} A")
    if "simulated_time" in plant:
        lines.append(f"  simulated / wall time  {plant['simulated_time']:.3f} s / {plant['wall_time']:.2f} s "
                     f"(real-time factor {plant['real_time_factor']:.2f}; whole run {result.wall_time:.1f} s)")
        if "missed_deadlines" in plant:
            steps = max(plant["steps"], 1.0)
            missed, stalls = plant["missed_deadlines"], plant["missed_deadlines_in_stalls"]
            lines.append(f"  real time: rate {plant['achieved_rate']:.0f} Hz, missed deadlines "
                         f"{100 * missed / steps:.1f} % ({stalls:.0f} of {missed:.0f} after stalls of the process), "
                         f"commands late "
                         f"{100 * plant['commands_late'] / steps:.1f} %, latency p50 "
                         f"{plant.get('latency_p50', 0) * 1e6:.0f} us, p99 {plant.get('latency_p99', 0) * 1e6:.0f} us")
            period = cpu_per_period(plant)
            if period is not None:
                us = {key: f"{value * 1e6:.0f}" for key, value in period.items()}
                lines.append(f"  CPU per period         {us['cpu']} us in the plant's process, {us['polling']} us of "
                             f"it polling toward the deadlines: the period's work {us['work']} us (the loop's "
                             f"{us['loop_work']}, the middleware's threads {us['middleware_threads']})")
        foc = result.reports.get("foc_node", {}).get("metrics", {})
        if "controller_link_p50" in foc:
            lines.append(f"  controller link        p50 {foc['controller_link_p50'] * 1e6:.0f} us, p99 "
                         f"{foc['controller_link_p99'] * 1e6:.0f} us, max {foc['controller_link_max'] * 1e6:.0f} us "
                         "(a position sample at the FOC to its command's receipt)")
    if result.twin and "final_slider_position" in ctrl:
        apart = ctrl["final_slider_position"] - result.twin["final_slider_position"]
        lines.append(f"  lock-step twin         ends at {result.twin['final_slider_position']:.5f} m (error "
                     f"{result.twin['final_error'] * 1e3:+.3f} mm): this run ends {apart * 1e3:+.3f} mm from it")
    foc = result.reports.get("foc_node", {}).get("metrics", {})
    if ctrl.get("link_lost_samples") or foc.get("link_lost_commands"):
        lines.append(f"  link losses            {ctrl.get('link_lost_samples', 0):.0f} joint samples, "
                     f"{foc.get('link_lost_commands', 0):.0f} current commands (sc_model.link's draws and outages)")
    for number, outcome in enumerate(result.goals, 1):
        g = outcome["goal"]
        what = f"{g['profile'] or 'point_to_point'} to {g['target_position']:.4f} m at {g['start_time']:g} s"
        line = f"  goal {number}  {what}: {outcome['status']}, {outcome['message']}"
        if "rms_tracking_error" in outcome and not outcome["message"].startswith("refused"):
            line += (f" (tracking RMS {outcome['rms_tracking_error'] * 1e3:.3f} mm, max "
                     f"{outcome['max_tracking_error'] * 1e3:.3f} mm, peak |iq*| {outcome['peak_current']:.2f} A)")
        lines.append(line)
    dropped = {f"{n}:{t}": c for n, r in result.reports.items() for t, c in r["dropped"].items() if c}
    if dropped:
        lines.append(f"  dropped messages       {dropped}")
    if result.failures:
        verdict = "FAILED: " + "; ".join(result.failures)
    elif result.not_real_time:
        verdict = "NOT REAL TIME: " + result.not_real_time + ("; TRIPPED: " + "; ".join(result.trips)
                                                               if result.trips else "")
    elif result.trips:
        verdict = "TRIPPED: " + "; ".join(result.trips)
    else:
        verdict = "ok"
    lines.append("  result                 " + verdict)
    if result.failures and result.trips:
        lines.append("  trips                  " + "; ".join(result.trips))
    return "\n".join(lines)
