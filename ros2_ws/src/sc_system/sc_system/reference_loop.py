"""Single-process reference loop: the closed loop's one period (sc_system.loop) iterated, without ROS.

Step k at t_k = k Tc, as in the lock-step protocol (sc_runtime.lockstep, docs/architecture.md): the blocks
the nodes run, in the order loop.py wires them, with the controller's goal schedule answering at every
position tick. The distributed run must reproduce this loop to round-off (tests hold it bit for bit).
"""

from __future__ import annotations

import functools
import math
import time as wall
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from sc_controller.config import (
    CONTROLLER_KEY,
    FOC_KEY,
    foc_gains,
    load_config,
    load_link_config,
    motor_model,
    nominal_params,
    position_gains,
)
from sc_controller.goals import Ended, Goal, GoalSchedule, load_goals
from sc_controller.laws.gains import MODES, FocGains, PositionGains
from sc_model.drive import drive_remeasure
from sc_model.kernel import pack
from sc_model.link import LinkParams, link_from_mapping, load_blocks, sample_lost
from sc_model.mechanism import slider_position
from sc_model.params import PlantParams, params_from_mapping
from sc_model.sensors import SensorParams, sensors_from_mapping
from sc_model.timing import StepSchedule, seconds
from sc_plant.config import load_cases, load_node_config
from sc_runtime.cli import OneLineParser, fail

from sc_system.loop import (
    TRACE,
    initial_delay_line,
    initial_loop_state,
    initial_sent_history,
    loop_joints,
    loop_parameters,
    loop_period,
)

TRACE_FIELDS = ("time", *TRACE)


class Setup(NamedTuple):
    """Everything a run needs, resolved from the YAML files and overrides."""

    plant: PlantParams
    nominal: PlantParams
    schedule: StepSchedule
    substeps: int
    initial_crank_angle: float
    branch_angle: float
    gains: PositionGains
    target_position: float
    foc: FocGains
    drive_current_limit: float
    actuation_delay: bool
    sensors: SensorParams = SensorParams()  # the plant's (ideal by default)
    speed_filter: float = 0.0  # the controller's speed_filter_time_constant [s]
    link: LinkParams = LinkParams()  # the controller's link (ideal by default)
    latency_compensation: bool = False  # the controller's latency-aware law (sc_controller.laws.predictor)
    latency_compensation_scale: float = 1.0  # the latency it assumes, as a multiple of the link's known one
    command_watchdog: float = 0.05  # the FOC's communication-loss watchdog [s]
    ramp_rate: float = 2000.0  # its ramp of iq* to zero [A/s]


@functools.cache
def _config_files() -> tuple[dict, dict, dict, dict, dict]:
    """plant.yaml, cases.yaml, the controller's and the FOC's sections of controller.yaml, link.yaml, read once per
    process (a study makes thousands of setups; the callers copy, never change them)."""
    return load_node_config(), load_cases(), load_config(CONTROLLER_KEY), load_config(FOC_KEY), load_link_config()


def make_setup(mode: str = "adaptive", case: str = "nominal", plant_overrides: dict | None = None,
               controller_overrides: dict | None = None, foc_overrides: dict | None = None,
               link_overrides: dict | None = None) -> Setup:
    """Resolve a scenario from sc_plant's plant.yaml and cases.yaml and sc_controller's controller.yaml and
    link.yaml, as the nodes do: the plant from its file, the controllers' models from theirs. ``link_overrides``:
    the link's parameters by their names without ``link.`` (latency, ...)."""
    plant_file, cases, controller_file, foc_file, link_file = _config_files()
    plant_cfg = {**plant_file, **cases[case], **(plant_overrides or {})}
    ctrl_cfg = {**controller_file, "mode": mode, **(controller_overrides or {})}
    foc_cfg = {**foc_file, **(foc_overrides or {})}
    return Setup(
        plant=params_from_mapping(plant_cfg),
        nominal=nominal_params(ctrl_cfg),
        schedule=StepSchedule(plant_cfg["current_loop_rate"], plant_cfg["position_loop_rate"], plant_cfg["clock_rate"]),
        substeps=int(plant_cfg["rk4_substeps"]),
        initial_crank_angle=float(plant_cfg["initial_crank_angle"]),
        branch_angle=float(ctrl_cfg["branch_angle"]),
        gains=position_gains(ctrl_cfg),
        target_position=float(ctrl_cfg["target_position"]),
        foc=foc_gains(foc_cfg, motor_model(foc_cfg)),
        drive_current_limit=float(plant_cfg["drive_current_limit"]),
        actuation_delay=bool(plant_cfg["actuation_delay"]),
        sensors=sensors_from_mapping(plant_cfg),
        speed_filter=float(ctrl_cfg["speed_filter_time_constant"]),
        link=link_from_mapping({**link_file, **{f"link.{k}": v for k, v in (link_overrides or {}).items()}}),
        latency_compensation=bool(ctrl_cfg["latency_compensation"]),
        latency_compensation_scale=float(ctrl_cfg["latency_compensation_scale"]),
        command_watchdog=float(foc_cfg["command_watchdog"]),
        ramp_rate=float(foc_cfg["ramp_rate"]),
    )


def held_where_it_starts(setup: Setup) -> Setup:
    """``setup`` with the slider held at its initial position until a goal (as run_system.py --goals runs)."""
    return setup._replace(target_position=slider_position(setup.initial_crank_angle, setup.plant))


def run_reference(setup: Setup, duration: float, goals: Sequence[Goal] = (),
                  goal_results: list[Ended] | None = None,
                  changes: Sequence[tuple[float, Setup]] = ()) -> dict[str, np.ndarray]:
    """Simulate ``duration`` [s]; return the position-loop samples as arrays named TRACE_FIELDS.

    The closed loop's one period (sc_system.loop.loop_period) iterated, the controller's goal schedule
    answering at each position tick from the measured joints. ``goals``: MoveSlider goals, sent before the
    run as run_system's --goals sends them (their keys: their indices); the results of those that end go to
    ``goal_results``. ``changes``: scripted events' setups, each in force from the first period at or after its time
    [s] (sc_system.events.setups_at), as the nodes apply them."""
    sched = setup.schedule
    params = loop_parameters(setup)
    schedule = GoalSchedule(setup.nominal, params.nominal, setup.target_position, setup.branch_angle)
    ended = []
    for key, goal in enumerate(goals):  # as position_controller_node takes them before its first sample
        refusal = schedule.submit(key, goal, setup.gains, setup.branch_angle, None, None)
        if refusal is not None:
            ended.append(Ended(key, refusal))
    x, line, sent = initial_loop_state(setup), initial_delay_line(setup), initial_sent_history(setup)
    steps, divider = sched.steps_for(duration), sched.position_divider
    trace = np.zeros((steps // divider + 1, len(TRACE)))
    angle, slider, iq_ref = TRACE.index("crank_angle"), TRACE.index("slider_position"), TRACE.index("iq_ref")
    setpoint = (0.0, 0.0, 0.0, 0.0)
    pending = list(changes)
    for k in range(steps + 1):
        while pending and sched.stamp_ns(k) >= round(pending[0][0] * 1e9):
            new = pending.pop(0)[1]
            if new.plant != setup.plant:
                drive_remeasure(x, pack(new.plant))  # (the loop's record begins with the drive's)
            setup, params = new, loop_parameters(new)
        tick = k % divider == 0 and not sample_lost(sched.stamp_ns(k), params.link, params.outages)
        if tick:  # the schedule's setpoint from the joints the law sees at this sample (none sees a lost one)
            t = seconds(sched.stamp_ns(k))
            joints = loop_joints(x, params.plant, params.drive)
            point, started = schedule.step(t, joints.slider_position, setup.gains, joints.crank_angle)
            setpoint = tuple(point)
            ended += started
        row = trace[k // divider]
        loop_period(k, x, setpoint, row, *params, line, sent, setup.speed_filter, sched.period_ns, divider,
                    setup.substeps)
        if tick:
            ended += schedule.observe(t, row[slider], row[iq_ref], row[angle])
    if goal_results is not None:
        goal_results.extend(ended)
    times = seconds(np.arange(len(trace), dtype=np.int64) * sched.stamp_ns(divider))
    return {"time": times, **{name: trace[:, i] for i, name in enumerate(TRACE)}}


def warm_up() -> None:
    """Compile every kernel a node may call, so that none compiles at a run's first sample (numba caches them
    beside the installed sources; make setup calls this): the paper's step with ideal sensors, then a move with
    every sensor and the controller's speed filter on."""
    run_reference(make_setup(), 0.002)
    sensors = {"encoder_resolution": 1024, "linear_scale_resolution": 1e-5, "current_noise": 0.01, "noise_seed": 1}
    moving = held_where_it_starts(make_setup("robust", "nominal", sensors, {"speed_filter_time_constant": 0.002}))
    run_reference(moving, 0.01, (Goal("point_to_point", 0.40, 0.5),))
    run_reference(make_setup(link_overrides={"latency": 0.001, "sample_loss": 0.5, "command_loss": 0.5}), 0.005)
    run_reference(make_setup(controller_overrides={"latency_compensation": True}, link_overrides={"latency": 0.002}),
                  0.005)
    load_blocks()  # and the nodes' calls of the link's blocks


def main(argv: list[str] | None = None) -> int:
    """Command line: run one scenario without ROS and print its end state (and its goals' results)."""
    parser = OneLineParser(prog="reference_loop", description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=MODES, default="adaptive")
    parser.add_argument("--case", choices=tuple(load_cases()), default="nominal")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--goals", metavar="FILE.yaml",
                        help="scripted MoveSlider goals, as run_system.py --goals (the slider holds at its initial "
                             "position until the first)")
    parser.add_argument("--events", metavar="FILE.yaml",
                        help="scripted parameter changes and link outages, as run_system.py --events")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.duration) and args.duration > 0):
        fail("reference_loop", f"--duration must be a finite number > 0, got {args.duration}")
    setup = make_setup(args.controller, args.case)
    goals: list[Goal] = []
    if args.goals:
        try:
            goals = load_goals(args.goals, setup.nominal)
        except ValueError as error:
            fail("reference_loop", f"--goals {error}")
        setup = held_where_it_starts(setup)
    changes: list = []
    if args.events:
        from sc_system.events import load_events, setups_at
        from sc_system.parameters import node_parameter_tables

        try:
            events = load_events(args.events, node_parameter_tables())
        except ValueError as error:
            fail("reference_loop", f"--events {error}")
        setup, changes = setups_at(events, args.controller, args.case,
                                   {"controller": {"target_position": setup.target_position}})
    results: list[Ended] = []
    start = wall.perf_counter()
    trace = run_reference(setup, args.duration, goals, results, changes)
    elapsed = wall.perf_counter() - start
    err = trace["slider_position"][-1] - trace["desired_position"][-1]
    print(f"{args.controller}/{args.case}: X = {trace['slider_position'][-1]:.5f} m, error {err * 1e3:+.3f} mm, "
          f"S(0) = {trace['sliding_surface'][0]:.3f} 1/s, peak |iq*| = {np.abs(trace['iq_ref']).max():.3f} A, "
          f"real-time factor {args.duration / elapsed:.2f}")
    for key, r in sorted(results, key=lambda ended: ended.key):
        print(f"  goal {key + 1}: {r.message}; final error {r.final_error * 1e3:+.3f} mm, tracking RMS "
              f"{r.rms_tracking_error * 1e3:.3f} mm, max {r.max_tracking_error * 1e3:.3f} mm, peak |iq*| "
              f"{r.peak_current:.2f} A")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
