"""Which node runs in which process, in which order they start, and where each process runs (network
namespace, CPUs, scheduling class)."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from sc_launch.errors import BadArgumentError

if TYPE_CHECKING:
    from sc_launch.options import RunOptions

PROCESSES = {  # process -> (package, executable, the nodes it hosts)
    "recorder": ("sc_bag", "recorder", ("recorder",)),
    "plant": ("sc_plant", "plant_node", ("plant_node",)),
    "foc": ("sc_controller", "foc_node", ("foc_node",)),
    "controller": ("sc_controller", "position_controller_node", ("position_controller_node",)),
    "composed": ("sc_system", "composed", ("plant_node", "foc_node", "position_controller_node")),
    "drive": ("sc_system", "composed", ("plant_node", "foc_node")),  # the power stage and its current loop
}
COMPOSED_DEFAULT = PROCESSES["composed"][2]  # what `ros2 run sc_system composed` hosts when named nothing
CHAIN = ("plant", "foc", "controller")  # the lock-step control chain (--pin keeps it on one CPU)
NODE_NAMES = {"plant": "plant_node", "foc": "foc_node", "controller": "position_controller_node",
              "recorder": "recorder"}
START_ORDER = {"processes": ("recorder", "controller", "foc", "plant"),  # the time master last
               "composed": ("recorder", "composed"),
               "drive": ("recorder", "controller", "drive")}
# The process of each deployment that hosts a node of the control chain.
HOSTS = {"processes": {short: short for short in CHAIN}, "composed": {short: "composed" for short in CHAIN},
         "drive": {"plant": "drive", "foc": "drive", "controller": "controller"}}


def deployment_processes(options: RunOptions) -> dict[str, tuple[str, ...]]:
    """The processes of the run, in start order (the recorder first, the plant last), and the nodes each hosts.

    ``--recorder-placement composed`` (composed and drive): the recorder in the process of the plant, first
    (it hears every node's declarations)."""
    order = START_ORDER[options.deployment]
    processes = {short: PROCESSES[short][2] for short in order if options.recording or short != "recorder"}
    plant_host = HOSTS[options.deployment]["plant"]
    if options.recording and plant_host != "plant" and options.recorder_placement == "composed":
        del processes["recorder"]
        processes[plant_host] = ("recorder", *processes[plant_host])
    return processes


def plant_process(deployment: str) -> str:
    """The process that hosts plant_node (the time master) in ``deployment``."""
    return HOSTS[deployment]["plant"]


def parse_netns(text: str) -> tuple[str, str]:
    """``NODE=NAMESPACE`` of --netns -> (process, namespace), or BadArgumentError with one line."""
    node, sep, name = text.partition("=")
    if not sep or not name:
        raise BadArgumentError(f"--netns {text!r} is not NODE=NAMESPACE")
    if node not in PROCESSES:
        raise BadArgumentError(f"--netns NODE must be one of {', '.join(PROCESSES)}, got {node!r}")
    return node, name


def parse_cpus(text: str) -> tuple[str, set[int]]:
    """``NODE=CPU[,CPU...]`` of --cpus -> (process, CPU set), or BadArgumentError with one line."""
    node, sep, cpus = text.partition("=")
    if node not in PROCESSES or not sep:
        raise BadArgumentError(f"--cpus {text!r} is not NODE=CPU[,CPU...] with NODE one of {', '.join(PROCESSES)}")
    try:
        chosen = {int(c) for c in cpus.split(",")}
    except ValueError:
        raise BadArgumentError(f"--cpus {text!r}: CPUs are integers, as in plant=0 or recorder=1,2") from None
    available = os.sched_getaffinity(0)
    if not chosen <= available:
        raise BadArgumentError(f"--cpus {text!r}: CPU(s) {sorted(chosen - available)} not available "
                               f"(this process may use {sorted(available)})")
    return node, chosen


def pinned_cpus(available: set[int]) -> dict[str, set[int]]:
    """--pin: the control chain (plant, FOC, controller, or their composed process) on one CPU, the
    recorder on the others.

    In lock-step the three nodes never compute at the same time (each waits for the other's
    answer), so one CPU costs them nothing and saves the cross-CPU wake-up of every message;
    the recorder, which works while they do, gets the rest of the machine. In lock-step the
    chain also runs under SCHED_BATCH (no wake-up preemption): a node that wakes the next one
    by a publish finishes its step and blocks before that one runs, one context switch
    instead of two (``make bench``: a few per cent less CPU per step).
    """
    chain = min(available)
    return {**{node: {chain} for node in (*CHAIN, "composed", "drive")}, "recorder": available - {chain} or {chain}}


def placement(options: RunOptions) -> tuple[dict[str, str], dict[str, set[int]], set[str]]:
    """(network namespaces, CPU sets, SCHED_BATCH processes) per process of the deployment."""
    hosts = HOSTS[options.deployment]

    def process(short: str) -> str:
        return hosts.get(short, short)

    netns = {process(node): name for node, name in (parse_netns(text) for text in options.netns)}
    cpus = {process(node): chosen for node, chosen in pinned_cpus(os.sched_getaffinity(0)).items()} \
        if options.pin else {}
    cpus.update((process(node), chosen) for node, chosen in (parse_cpus(text) for text in options.cpus))
    batch = {process(node) for node in CHAIN} if options.pin and options.lockstep else set()
    return netns, cpus, batch
