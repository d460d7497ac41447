"""Which node runs in which process, per deployment, in start order (the time master last), and where --netns,
--cpus and --pin put the processes."""

from __future__ import annotations

import pytest
from sc_launch import RunOptions
from sc_launch.deployment import deployment_processes, placement, plant_process

CHAIN = ("plant_node", "foc_node", "position_controller_node")


@pytest.mark.parametrize(("options", "expected"), [
    ({"deployment": "processes"}, {"recorder": ("recorder",), "controller": ("position_controller_node",),
                                   "foc": ("foc_node",), "plant": ("plant_node",)}),
    ({"deployment": "composed"}, {"composed": ("recorder", *CHAIN)}),
    ({"deployment": "composed", "recorder_placement": "own"}, {"recorder": ("recorder",), "composed": CHAIN}),
    ({"deployment": "drive"}, {"controller": ("position_controller_node",),
                               "drive": ("recorder", "plant_node", "foc_node")}),
    ({"deployment": "drive", "recorder_placement": "own"},
     {"recorder": ("recorder",), "controller": ("position_controller_node",), "drive": ("plant_node", "foc_node")}),
    ({"deployment": "drive", "no_record": True}, {"controller": ("position_controller_node",),
                                                  "drive": ("plant_node", "foc_node")}),
])
def test_each_deployment_hosts_every_node_once_and_starts_the_time_master_last(tmp_path, options, expected):
    processes = deployment_processes(RunOptions(out=str(tmp_path), **options))
    assert processes == expected and list(processes) == list(expected)  # the order too
    assert plant_process(options["deployment"]) == list(processes)[-1]  # the plant's process starts last


def test_the_drive_deployment_places_the_controller_on_its_own_host_and_the_drive_on_one_cpu(tmp_path):
    options = RunOptions(out=str(tmp_path), deployment="drive", netns=["controller=ctl", "plant=drv"], pin=True)
    netns, cpus, batch = placement(options)
    assert netns == {"controller": "ctl", "drive": "drv"}  # --netns plant= names the drive's process
    assert cpus["drive"] == cpus["controller"] and batch == {"drive", "controller"}
