"""Namespaces: two axes in one domain, side by side (run_system --namespace, i.e. -r __ns:=/axisN on every
node): no cross-talk, each axis's bag equal to its own solo run (the reference loop) bit for bit, and the bag
tools reading each axis by its namespace."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import start_run_system, stop
from sc_bag.analyze import load_run
from sc_bag.bag_reader import Bag, BagError
from sc_model.timing import seconds
from sc_runtime.cdr import decode_joint_state
from sc_system.reference_loop import make_setup, run_reference

DURATION = 0.6
AXES = {"/axis1": ("adaptive", "nominal"), "/axis2": ("robust", "load")}


def _joints(bag: Bag) -> np.ndarray:
    rows = [(seconds(stamp), *positions)
            for stamp, _, positions, _ in (decode_joint_state(m.data) for m in bag.raw(["/joint_states"]))]
    return np.array(rows)


def test_two_axes_side_by_side_each_equal_to_its_solo_run(tmp_path):
    procs = {}
    try:
        for namespace, (controller, case) in AXES.items():
            procs[namespace] = start_run_system(tmp_path / namespace.strip("/"), "--namespace", namespace,
                                                "--controller", controller, "--case", case,
                                                "--duration", str(DURATION), "--deployment", "composed")
        outputs = {ns: proc.communicate(timeout=240)[0] for ns, proc in procs.items()}
    finally:
        stop(*procs.values())
    for namespace, proc in procs.items():
        assert proc.returncode == 0, outputs[namespace]
    for namespace, (controller, case) in AXES.items():
        out = tmp_path / namespace.strip("/")
        run = json.loads((out / "run.json").read_text())
        plant = run["reports"]["plant_node"]
        # The axis's own topics only, and nothing dropped: no message of the other axis reached it.
        assert set(plant["published"]) == {f"{namespace}/{t}" for t in ("clock", "drive/state", "joint_states")}
        assert all(n == 0 for report in run["reports"].values() for n in report["dropped"].values()), run["reports"]
        steps = round(DURATION * 5000)
        assert plant["received"] == {f"{namespace}/drive/pwm_command": steps + 1}
        bag = Bag(out)
        assert bag.namespace == namespace
        joints = _joints(bag)
        ref = run_reference(make_setup(controller, case), DURATION)
        np.testing.assert_array_equal(joints[:, 0], ref["time"])
        assert np.array_equal(joints[:, 1], ref["crank_angle"]) and np.array_equal(joints[:, 2], ref["slider_position"])
        analysed = load_run(out)  # labels from the axis's own bag (its metadata), not the other axis's
        assert (analysed.controller, analysed.case) == (controller, case)


def test_a_bag_read_in_a_namespace_it_does_not_hold_is_refused_in_one_line(tmp_path):
    from conftest import run_system

    result, _ = run_system(tmp_path, "--namespace", "/axis7", "--duration", "0.05", "--deployment", "composed")
    assert result.returncode == 0, result.stdout
    assert Bag(tmp_path, namespace="/axis7").namespace == "/axis7"
    with pytest.raises(BagError, match="no axis in namespace /axis1 .the bag holds /axis7."):
        Bag(tmp_path, namespace="/axis1")
