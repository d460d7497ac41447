"""The batch engine and the studies: the paper's six cases as a study equal the reference loop at every sample;
the study's table and summary; bad specs refused with one line naming the key."""

import csv
import json
import pathlib

import numpy as np
import pytest
from ament_index_python.packages import get_package_share_directory
from sc_study.batch import TRACE, simulate, times
from sc_study.spec import SpecError, load_study, scenario_setup
from sc_study.study import main, run_study
from sc_system.reference_loop import make_setup, run_reference

CONFIG = pathlib.Path(get_package_share_directory("sc_study")) / "config"
PAPER = {(0.0, 0.0): "nominal", (1.4, 0.0): "load", (1.4, 5.0): "load_disturbance"}


def test_the_paper_cases_as_a_study_equal_the_reference_loop_at_every_sample():
    study = load_study(CONFIG / "paper_cases.yaml")
    assert len(study.scenarios) == 8  # 2 modes x 2 loads x 2 forces
    setups = [scenario_setup(s, study.case)[0] for s in study.scenarios]
    traces = simulate(setups, study.duration)
    checked = 0
    for scenario, trace in zip(study.scenarios, traces, strict=True):
        v = scenario.values
        case = PAPER.get((v["plant.load_mass"], v["plant.external_force"]))
        ref = run_reference(make_setup(v["controller.mode"], case) if case else
                            make_setup(v["controller.mode"], "nominal", {"load_mass": v["plant.load_mass"],
                                                                         "external_force": v["plant.external_force"]}),
                            study.duration)
        np.testing.assert_array_equal(times(setups[0].schedule, study.duration), ref["time"])
        assert np.max(np.abs(trace[:, TRACE.index("crank_angle")] - ref["crank_angle"])) <= 1e-9
        for j, name in enumerate(TRACE):
            assert np.max(np.abs(trace[:, j] - ref[name])) <= 1e-9, (v, name)
        checked += case is not None
    assert checked == 6


def test_a_study_writes_its_table_and_summary(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("duration: 1.0\naxes:\n  controller.mode: [robust, adaptive]\n"
                    "  plant.load_mass: {from: 0.0, to: 2.0, count: 3}\n"
                    "random:\n  samples: 2\n  seed: 7\n  plant.torque_constant: {relative: [-0.2, 0.2]}\n"
                    "fixed:\n  controller.k_gain: 0.6\n")
    assert main([str(spec), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "out" / "scenarios.csv")))
    assert len(rows) == 12 and [r["scenario"] for r in rows] == [str(i) for i in range(12)]
    assert {r["controller.mode"] for r in rows} == {"robust", "adaptive"}
    kt = [float(r["plant.torque_constant"]) for r in rows]
    assert len(set(kt)) == 12 and all(0.8 * 0.5 <= k <= 1.2 * 2.0 for k in kt)  # drawn, seeded
    again = run_study(load_study(spec))
    assert [r["plant.torque_constant"] for r in again] == kt  # the seed makes the same draws
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["scenarios"] == 12 and summary["spec"]["fixed"] == {"controller.k_gain": 0.6}
    assert summary["version"].startswith("0.1.0")
    # A row's metrics are the reference loop's run of the same values.
    first = again[0]
    ref = run_reference(make_setup("robust", "nominal", {"load_mass": 0.0, "torque_constant": kt[0]},
                                   {"k_gain": 0.6}), 1.0)
    assert first["final_error"] == ref["slider_position"][-1] - 0.4425
    assert first["peak_iq_ref"] == np.abs(ref["iq_ref"]).max()


BAD_SPECS = [
    ("{}\n- 1", "not YAML"),
    ("[1, 2]", "a mapping expected"),
    ("durations: 3", "durations: unknown key"),
    ("duration: -1", "duration: a number of seconds in (0, 600]"),
    ("case: heavy", "case: one of nominal, load, load_disturbance"),
    ("axes:\n  plant.load_mass: []", "axes.plant.load_mass: the axis is empty"),
    ("axes:\n  plant.load_mass: [-1.0]", "axes.plant.load_mass: plant.load_mass must be >= 0"),
    ("axes:\n  plant.mass_of_moon: [1.0]", "plant has no parameter 'mass_of_moon'"),
    ("axes:\n  robot.load_mass: [1.0]", "is not NODE.NAME with NODE one of plant, controller, foc"),
    ("axes:\n  controller.mode: [robust, fuzzy]", "controller.mode must be one of robust, adaptive"),
    ("axes:\n  plant.load_mass: {from: 0, to: 5, count: 0}", "count must be an integer >= 1"),
    ("axes:\n  plant.load_mass: 3", "a list of values or {from, to, count}"),
    ("random:\n  plant.load_mass: {gaussian: [0, 1]}", "random.plant.load_mass: one of {uniform"),
    ("random:\n  plant.load_mass: {uniform: [2, 1]}", "uniform [2, 1] is empty"),
    ("random:\n  samples: 0\n  plant.load_mass: {uniform: [0, 1]}", "random.samples: an integer >= 1"),
    ("axes:\n  plant.load_mass: [1.0]\nfixed:\n  plant.load_mass: 2.0", "set in more than one of"),
    ("fixed:\n  controller.current_limit: 50.0", "current_limit must be below the drive's over-current trip"),
]


@pytest.mark.parametrize(("text", "reason"), BAD_SPECS, ids=[r for _, r in BAD_SPECS])
def test_a_bad_spec_gives_one_line_naming_the_key_and_writes_nothing(tmp_path, capsys, text, reason):
    spec = tmp_path / "spec.yaml"
    spec.write_text(text + "\n")
    assert main([str(spec), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and reason in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_a_missing_spec_file():
    with pytest.raises(SpecError, match="cannot read it"):
        load_study("/nonexistent/spec.yaml")


def test_a_local_dask_cluster_of_two_workers_gives_the_in_process_results(tmp_path):
    from sc_study.study import cluster_client

    spec = tmp_path / "spec.yaml"
    spec.write_text("duration: 0.5\naxes:\n  controller.mode: [robust, adaptive]\n"
                    "  plant.load_mass: {from: 0.0, to: 3.0, count: 4}\n"
                    "random:\n  samples: 2\n  seed: 3\n  plant.external_force: {uniform: [-5.0, 5.0]}\n")
    study = load_study(spec)
    here = run_study(study, chunk=3)
    with cluster_client(2, None) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        there = run_study(study, client=client, threads=1, chunk=3)  # 6 chunks over the two workers
    assert len(here) == 16 and json.dumps(there) == json.dumps(here)  # every value (NaN too), in scenario order


def test_the_report_maps_the_worst_draw_of_each_grid_point(tmp_path):
    from sc_study.maps import grid

    rows = [{"x": x, "y": y, "final_error": e, "diverged": d, "tripped": False}
            for x, y, e, d in ((0.0, 0.0, 1e-4, False), (0.0, 0.0, -3e-4, False), (1.0, 0.0, 2e-4, True),
                               (0.0, 1.0, 5e-4, False))]
    xs, ys, values = grid(rows, "x", "y", "final_error")
    assert list(xs) == [0.0, 1.0] and list(ys) == [0.0, 1.0]
    assert values[0, 0] == 3e-4 and values[0, 1] == np.inf and values[1, 0] == 5e-4 and np.isnan(values[1, 1])
    spec = tmp_path / "spec.yaml"
    spec.write_text("duration: 0.5\naxes:\n  controller.mode: [robust, adaptive]\n"
                    "  plant.load_mass: [0.0, 2.0, 4.0]\n  plant.external_force: [-5.0, 0.0, 5.0]\n")
    assert main([str(spec), "--out", str(tmp_path / "out"), "--maps", "final_error,saturation_time"]) == 0
    report = (tmp_path / "out" / "summary.md").read_text()
    assert "| robust | 9 |" in report and "![map_final_error](map_final_error.png)" in report
    for name in ("map_final_error.png", "map_saturation_time.png"):
        assert (tmp_path / "out" / name).stat().st_size > 10_000
    assert main([str(spec), "--out", str(tmp_path / "bad"), "--maps", "beauty"]) == 2
    assert main([str(spec), "--out", str(tmp_path / "bad"), "--map-axes", "plant.load_mass"]) == 2
    assert not (tmp_path / "bad").exists()


def test_a_coarser_encoder_costs_final_error_and_current_ripple():
    """The shipped encoder study (the load case, the speed from the counted angle by a 2 ms filtered difference):
    with an ideal angle the run is the reference loop's; at 256 counts per revolution the adaptive law's final
    error grows several-fold and the current ripple a hundred-fold."""
    from sc_study.study import run_study

    study = load_study(CONFIG / "encoder.yaml")
    rows = {(r["controller.mode"], r["plant.encoder_resolution"]): r for r in run_study(study)}
    ideal = run_reference(make_setup("adaptive", "load", controller_overrides={"speed_filter_time_constant": 0.002}),
                          3.0)
    assert rows[("adaptive", 0)]["final_error"] == ideal["slider_position"][-1] - 0.4425
    ripple = [rows[("adaptive", n)]["current_ripple"] for n in (0, 16384, 4096, 1024, 256)]
    error = [abs(rows[("adaptive", n)]["final_error"]) for n in (0, 16384, 4096, 1024, 256)]
    assert ripple == sorted(ripple) and ripple[-1] > 100 * ripple[0]  # coarser: more ripple, every step
    assert error[-1] > 5 * error[0] and error[-1] > 0.5e-3 > error[0]  # 256 counts break the 0.5 mm promise
    assert not any(r["tripped"] or r["diverged"] for r in rows.values())


def test_motions_as_study_axes_equal_the_reference_loop_with_the_same_goal(tmp_path):
    """A point-to-point move and a reciprocation from the initial position (the controller's goal schedule) in the
    load case: the batch equals the reference loop given the same goal (<= 1e-9 rad), and the tracking metrics
    are those of X - X_d; a motion the controller would refuse is refused by the spec, naming the scenario."""
    from sc_controller.goals import Goal

    spec = tmp_path / "spec.yaml"
    spec.write_text("duration: 3.0\ncase: load\naxes:\n  controller.mode: [robust, adaptive]\n"
                    "  motion.profile: [point_to_point, reciprocate]\nfixed:\n  motion.target_position: 0.4425\n"
                    "  motion.duration: 1.0\n  motion.cycles: 2\n")
    study = load_study(spec)
    rows = run_study(study)
    for scenario, row in zip(study.scenarios, rows, strict=True):
        setup, goals = scenario_setup(scenario, study.case)
        v = scenario.values
        assert goals == (Goal(v["motion.profile"], 0.4425, 1.0, 2, 0.0, 0.0),)
        ref = run_reference(setup, 3.0, goals)
        trace = simulate([setup], 3.0, [goals])[0]
        assert np.max(np.abs(trace[:, TRACE.index("crank_angle")] - ref["crank_angle"])) <= 1e-9
        assert np.max(np.abs(trace[:, TRACE.index("desired_position")] - ref["desired_position"])) <= 1e-12
        tracking = ref["slider_position"] - ref["desired_position"]
        assert abs(row["rms_tracking_error"] - np.sqrt(np.mean(tracking ** 2))) <= 1e-9
    moves = {r["controller.mode"]: r for r in rows if r["motion.profile"] == "point_to_point"}
    assert moves["adaptive"]["max_tracking_error"] > moves["robust"]["max_tracking_error"]  # README: while tracking
    spec.write_text("axes:\n  motion.profile: [point_to_point]\nfixed:\n  motion.target_position: 0.4425\n"
                    "  motion.duration: 0.02\n")
    with pytest.raises(SpecError, match="scenario 0 .*motion: .*predicts a peak current"):
        run_study(load_study(spec))


def test_the_stability_metric_tells_a_dying_error_from_a_limit_cycle_and_a_growing_one():
    """sc_model.metrics.unstable on signals of known behaviour (crank angle errors [rad], 1 kHz, 4 s)."""
    import math

    from sc_model.metrics import error_envelope_growth, unstable

    t = np.arange(4001) * 1e-3
    dying = 0.2 * np.exp(-3.0 * t) * np.sin(2 * math.pi * 3 * t)
    cycle = 0.15 * np.sin(2 * math.pi * 7.3 * t)  # a current-limited loop's limit cycle: neither grows nor dies
    growing = 0.01 * np.exp(0.5 * t) * np.sin(2 * math.pi * 5 * t)
    ripple = 5e-4 * np.sin(2 * math.pi * 50 * t)  # a settled error's ripple, below the floor
    tracking = 0.02 * np.sin(2 * math.pi * 1.0 * t)  # a periodic motion's steady tracking error, period 1 s
    assert not unstable(t, dying, False) and error_envelope_growth(t, dying)[1] < 0.1
    assert unstable(t, cycle, False) and error_envelope_growth(t, cycle)[1] == pytest.approx(1.0, abs=1e-2)
    assert not unstable(t, 0.9 * dying + 0.3 * cycle * np.exp(-0.2 * t), False)  # a small one that dies slowly
    assert unstable(t, growing, False)
    assert error_envelope_growth(t, growing)[1] == pytest.approx(math.exp(0.5), rel=0.05)
    assert not unstable(t, ripple, False)
    assert not unstable(t, tracking, False, period=1.0)  # its change over one period is nil
    assert unstable(t, tracking + 0.15 * np.sin(2 * math.pi * 2.7 * t), False, period=1.0)  # a cycle beside it
    assert unstable(t, dying, True)  # diverged
    assert unstable(t, np.where(t > 3.5, 4.0, dying), False)  # the crank more than pi off its setpoint
    assert math.isnan(error_envelope_growth(t[:1500], dying[:1500])[1])  # shorter than two windows


def test_the_link_is_an_axis_of_a_study_set_once_for_both_its_ends(tmp_path):
    from sc_study.spec import load_study_spec

    study = load_study_spec({"duration": 1.0, "case": "load", "axes": {
        "link.latency": [0.0, 0.02], "link.outage_ends": [[0.42], [0.48]]},
        "fixed": {"controller.mode": "robust", "link.outage_starts": [0.4]}}, "spec")
    rows = run_study(study)
    assert len(rows) == 4
    for row in rows:
        link = {"latency": row["link.latency"], "outage_starts": (0.4,), "outage_ends": tuple(row["link.outage_ends"])}
        ref = run_reference(make_setup("robust", "load", link_overrides=link), 1.0)
        assert row["final_error"] == pytest.approx(ref["slider_position"][-1] - ref["desired_position"][-1], abs=1e-12)
        assert row["tripped"] == (link["outage_ends"] == (0.48,))  # 80 ms trips the drive's 50 ms watchdog, 20 ms not
    with pytest.raises(SpecError, match="the link has two ends, set it once as 'link.latency'"):
        load_study_spec({"duration": 1.0, "axes": {"controller.link.latency": [0.0, 0.01]}}, "spec")
    with pytest.raises(SpecError, match="link.sample_loss must be <= 1"):
        load_study_spec({"duration": 1.0, "axes": {"link.sample_loss": [0.5, 1.5]}}, "spec")


def test_the_delay_margin_predicted_from_the_linearised_loop_is_the_one_the_batch_engine_measures():
    """sc_study.delay_margin: the robust law's margin at the step's target (load case), predicted and measured within
    35 % (the paper's gains: 82 vs 92 ms here; the fast set 14 vs 20 ms); the fast set's far smaller; at 0.7 of the
    measured margin the step holds, at 1.3 of it the loop is lost."""
    from sc_model.metrics import unstable
    from sc_study.delay_margin import measured_margins, predicted_margin
    from sc_study.study import COLUMN

    paper = make_setup("robust", "load")
    fast = make_setup("robust", "load", controller_overrides={"lambda_e": 30.0, "k_gain": 5.0})
    measured = measured_margins([paper, fast])
    predicted = [predicted_margin(paper), predicted_margin(fast)]
    for margin, prediction in zip(measured, predicted, strict=True):
        assert prediction.delay_margin == pytest.approx(margin, rel=0.35)
        assert prediction.phase_margin > 0.0 and prediction.crossover > 0.0
    assert measured[1] < 0.3 * measured[0]
    setups = [paper._replace(link=paper.link._replace(latency=factor * measured[0])) for factor in (0.7, 1.3)]
    traces = simulate(setups, 5.0)
    t = times(paper.schedule, 5.0)
    assert [unstable(t, trace[:, COLUMN["error"]], False) for trace in traces] == [False, True]


def test_the_latency_aware_law_holds_where_the_paper_law_is_lost_and_a_wrong_latency_costs_it():
    """controller.latency_compensation (sc_controller.laws.predictor), the robust law with the fast gains (measured
    margin ~20 ms without it) and a 40 ms link: lost without the predictor, held with it, and lost again when the
    latency it assumes is 50 % too high (its measured margin then ~32 ms)."""
    from sc_model.metrics import unstable
    from sc_study.study import COLUMN

    def setup(**controller):
        return make_setup("robust", "load", controller_overrides={"lambda_e": 30.0, "k_gain": 5.0, **controller},
                          link_overrides={"latency": 0.04})

    setups = [setup(), setup(latency_compensation=True), setup(latency_compensation=True,
                                                               latency_compensation_scale=1.5)]
    traces = simulate(setups, 5.0)
    t = times(setups[0].schedule, 5.0)
    assert [unstable(t, trace[:, COLUMN["error"]], False) for trace in traces] == [True, False, True]
    final = traces[1][-1, COLUMN["slider_position"]] - traces[1][-1, COLUMN["desired_position"]]
    assert abs(final) < 0.5e-3  # and it keeps the step's promise over the 40 ms link
    reference = run_reference(setups[1], 5.0)
    assert np.max(np.abs(reference["crank_angle"] - traces[1][:, 0])) <= 1e-9  # one block for both loops


def test_a_study_scenario_takes_the_same_events_file_as_a_run():
    """A spec's ``events`` (sc_system.events, the file run_system --events takes): every scenario runs with them, on
    the reference loop, as a distributed run does (tests/test_events.py holds that one to it)."""
    from sc_study.spec import load_study_spec
    from sc_system.events import load_events, setups_at
    from sc_system.parameters import node_parameter_tables

    events = pathlib.Path(get_package_share_directory("sc_system")) / "config" / "events_example.yaml"
    spec = {"duration": 3.0, "axes": {"controller.mode": ["robust", "adaptive"]}}
    with_events = run_study(load_study_spec({**spec, "events": str(events)}, "spec"))
    without = run_study(load_study_spec(spec, "spec"))
    for row, plain in zip(with_events, without, strict=True):
        setup, changes = setups_at(load_events(str(events), node_parameter_tables()), row["controller.mode"])
        ref = run_reference(setup, 3.0, (), None, changes)
        assert row["final_error"] == ref["slider_position"][-1] - ref["desired_position"][-1]
        assert row["final_error"] != plain["final_error"]  # the 1.4 kg load from 1.5 s, the outage at 2.5 s
    with pytest.raises(SpecError, match="events: .*event 1: time must be"):
        bad = pathlib.Path("/tmp") / "sc_bad_events.yaml"
        bad.write_text("- {time: -1, outage: 0.01}\n")
        load_study_spec({**spec, "events": str(bad)}, "spec")
