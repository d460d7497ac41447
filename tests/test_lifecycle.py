"""The managed drive: plant_node and foc_node as lifecycle nodes, driven with launch_scripts/lifecycle.py (the
stand-in for `ros2 lifecycle set`) as a user would, in lock-step.

Inactive, the plant holds (lock-step) and the FOC answers with zero voltage; a pause of the plant changes no
value of the run; cleanup and a new activation start a second run from t = 0, equal to the first. Hostile
requests (transitions by id that the state does not offer, unknown ids, a reset in every state) are refused or
answered, and the nodes go on serving: the run that follows is the reference run.

Shutdown (any state -> finalized) ends a node's run (sc_runtime.managed): its report goes out and a node alone in
its process exits 0 (by design: finalized is the state just before the node is destroyed, with nothing left to
run; in a container it stays until the container's other nodes are done). Until then (its report waits up to 5 s
for a listener, sc_runtime.reports) a finalized node serves: get_state says finalized, it offers no transition
and refuses every one, by id (each of lifecycle_msgs/Transition's and unknown ones) and by label, and refuses a
reset (the run is over)."""

from __future__ import annotations

import math
import pathlib
import subprocess
import sys
import time

import numpy as np
from conftest import Probe, shared_memory_ports_held
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from sc_interfaces.msg import PwmCommand, RunReport
from sc_runtime.messages import from_stamp
from sc_runtime.qos import REPORT_QOS
from sc_system.reference_loop import make_setup, run_reference
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from test_by_hand import _command, _stop_all

LIFECYCLE = pathlib.Path(__file__).resolve().parents[1] / "launch_scripts" / "lifecycle.py"
MANUAL = ["-p", "autostart:=false"]


def lifecycle(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(LIFECYCLE), *args], capture_output=True, text=True, timeout=60)


def _joints(probe: Probe) -> np.ndarray:
    return np.array([[from_stamp(m.header.stamp), *m.position] for m in list(probe.messages["/joint_states"])])


def _wait_for(predicate, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


# Transitions by id alone (no label, as a lifecycle manager other than ros2cli may send them) that an
# unconfigured node does not offer, and ids that are no transition at all: each refused.
UNAVAILABLE_TRANSITIONS = (Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_DEACTIVATE,
                           Transition.TRANSITION_CLEANUP, Transition.TRANSITION_ACTIVE_SHUTDOWN,
                           Transition.TRANSITION_ON_CONFIGURE_SUCCESS, Transition.TRANSITION_DESTROY, 99, 255)
# A finalized node offers no transition: every id of lifecycle_msgs/Transition (the callbacks' return codes 97-99
# among them) and ids that are none, each refused; and by label, those that would bring it back.
EVERY_TRANSITION = (*sorted(v for k, v in vars(Transition).items() if k.startswith("TRANSITION_")), 100, 255)
LABELS = ("configure", "activate", "shutdown")
REFUSED = {"unconfigured": UNAVAILABLE_TRANSITIONS, "finalized": EVERY_TRANSITION}  # by id, in these states
RUN_OVER = "the node's run is over: nothing to reset"  # a finalized node's answer to ~/reset_fault


def _client(probe: Probe, srv_type, name: str):
    """The probe's client of the service ``name``, made once and kept (matched once, it is answered at once after)."""
    clients = probe.__dict__.setdefault("clients", {})
    if name not in clients:
        clients[name] = probe.node.create_client(srv_type, name)
    assert clients[name].wait_for_service(timeout_sec=30.0), name
    return clients[name]


def _ask(probe: Probe, calls: list[tuple], procs: tuple[subprocess.Popen, ...] = (), depth: int = 8) -> list:
    """The answers to ``calls`` (service type, name, request), asked together, at most ``depth`` waiting at a service
    (it keeps ten): a node serves its services every 50 ms (sc_runtime.executor), a few requests each time, so that
    forty requests asked one after the other take seconds. A request whose answer is lost (in discovery) is asked
    again, twice at most; ``procs``: the processes that serve them (their exit codes said if they do not answer)."""
    answers: list = [None] * len(calls)
    for _ in range(3):
        queue = [i for i, answer in enumerate(answers) if answer is None]
        waiting: dict[int, tuple] = {}  # request -> (its future, when it counts as lost)
        while queue or waiting:
            for i in list(queue):
                if sum(calls[j][1] == calls[i][1] for j in waiting) < depth:
                    queue.remove(i)
                    future = _client(probe, *calls[i][:2]).call_async(calls[i][2])
                    waiting[i] = (future, time.monotonic() + 5.0)
            for i, (future, lost) in list(waiting.items()):
                if future.done():
                    answers[i] = future.result()
                if future.done() or time.monotonic() > lost:
                    del waiting[i]
            time.sleep(0.005)
    unanswered = [calls[i][1] for i, answer in enumerate(answers) if answer is None]
    assert not unanswered, f"no answer from {unanswered} (exit codes: {[proc.poll() for proc in procs]})"
    return answers


def _call(probe: Probe, srv_type, name: str, request):
    """The answer of the service ``name`` to ``request`` (asked again if a first answer is lost in discovery)."""
    return _ask(probe, [(srv_type, name, request)])[0]


def _hostile_requests(probe: Probe, procs: list[subprocess.Popen], states: dict[str, str]) -> None:
    """In each node's state: the transitions offered (finalized: none), every unavailable transition by id refused
    (unconfigured: UNAVAILABLE_TRANSITIONS; finalized: every one, by id and by label), a reset answered (finalized:
    refused, the run is over), the nodes alive and serving, in the same state."""
    calls, rows = [], []  # the requests of every node, asked together; what each answer must be
    for node, state in states.items():
        calls.append((GetAvailableTransitions, f"{node}/get_available_transitions", GetAvailableTransitions.Request()))
        rows.append((node, state, "offered"))
        requests = [Transition(id=transition) for transition in REFUSED.get(state, ())]
        if state == "finalized":
            requests += [Transition(label=label) for label in LABELS]
        for transition in requests:
            calls.append((ChangeState, f"{node}/change_state", ChangeState.Request(transition=transition)))
            rows.append((node, state, transition))
        calls.append((Trigger, f"{node}/reset_fault", Trigger.Request()))
        rows.append((node, state, "reset"))
        calls.append((GetState, f"{node}/get_state", GetState.Request()))  # (refused requests change no state)
        rows.append((node, state, "state"))
    for (node, state, what), answer in zip(rows, _ask(probe, calls, tuple(procs)), strict=True):
        if what == "offered":
            offered = {t.transition.id for t in answer.available_transitions}
            assert not offered & set(REFUSED.get(state, ())), (node, state, offered)
        elif what == "reset":
            assert answer.message, (node, state)  # answered, with what it did
            if state == "finalized":
                assert (answer.success, answer.message) == (False, RUN_OVER), (node, answer)
        elif what == "state":
            assert answer.current_state.label == state, (node, state, answer.current_state.label)
        else:
            assert not answer.success, (node, state, what)
    assert all(proc.poll() is None for proc in procs), [proc.returncode for proc in procs]


def test_the_drive_driven_through_its_life_cycle_by_hand():
    procs: list[subprocess.Popen] = []
    with Probe("lifecycle_probe") as probe:
        probe.record(JointState, "/joint_states")
        probe.record(PwmCommand, "/drive/pwm_command")
        try:
            foc = subprocess.Popen(_command("foc") + MANUAL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True)
            procs.append(foc)
            procs.append(subprocess.Popen(_command("controller"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                          text=True))
            plant = subprocess.Popen(_command("plant") + MANUAL + ["-p", "duration:=0.0"], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
            procs.append(plant)
            _hostile_requests(probe, procs, {"/plant_node": "unconfigured", "/foc_node": "unconfigured"})
            # What the states offer, and one line (exit 2) for a transition they do not. The state is all the tool
            # prints on stdout, also when Fast DDS reports trouble (here a shared-memory port another process holds,
            # as in a CI run where its error came first on stdout): the middleware's messages go to stderr.
            with shared_memory_ports_held() as held:
                state = lifecycle("get", "/plant_node")
            complained = "RTPS_TRANSPORT_SHM" in state.stderr and "open_and_lock_file failed" in state.stderr
            assert held and complained, (held, state)
            assert (state.returncode, state.stdout) == (0, "/plant_node: unconfigured\n"), state
            refused = lifecycle("set", "/plant_node", "activate")
            assert refused.returncode == 2, refused
            assert refused.stderr == ("lifecycle: /plant_node: activate is not a transition of state unconfigured "
                                      "(it offers configure, shutdown)\n")
            missing = lifecycle("set", "/no_such_node", "configure")
            assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "/no_such_node" in missing.stderr
            for node, transition, state in (("/foc_node", "configure", "inactive"),
                                            ("/plant_node", "configure", "inactive"),
                                            ("/foc_node", "activate", "active")):
                done = lifecycle("set", node, transition)
                assert (done.returncode, done.stdout) == (0, f"{node}: {state}\n"), done
            _hostile_requests(probe, procs, {"/plant_node": "inactive", "/foc_node": "active"})
            time.sleep(1.0)
            assert not probe.messages["/joint_states"]  # configured but inactive: the run has not begun
            assert lifecycle("set", "/plant_node", "activate").returncode == 0  # the power stage: the run begins
            _wait_for(lambda: len(probe.messages["/joint_states"]) > 200)
            _hostile_requests(probe, procs, {"/plant_node": "active", "/foc_node": "active"})  # while it runs
            # Deactivated, the lock-step plant holds: no sample, the simulated time stands.
            assert lifecycle("set", "/plant_node", "deactivate").stdout == "/plant_node: inactive\n"
            held = len(probe.messages["/joint_states"])
            time.sleep(1.0)
            assert len(probe.messages["/joint_states"]) == held
            assert lifecycle("set", "/plant_node", "activate").returncode == 0
            _wait_for(lambda: len(probe.messages["/joint_states"]) > held + 200)
            # The FOC deactivated: zero voltage (every phase at mid-bus) while the plant runs on.
            assert lifecycle("set", "/foc_node", "deactivate").stdout == "/foc_node: inactive\n"
            sent = len(probe.messages["/drive/pwm_command"])

            def zeroed() -> list[bool]:
                return [(m.duty_a, m.duty_b, m.duty_c) == (0.5, 0.5, 0.5)
                        for m in list(probe.messages["/drive/pwm_command"])[sent:]]

            _wait_for(lambda: sum(zeroed()) > 500)
            # From the switch on, every command is zero voltage. (The probe may still be taking ones sent before it: 20
            # a millisecond at 4x real time; 10 were allowed, and more came once under the whole suite. At most a
            # second of them.)
            zero = zeroed()
            first = zero.index(True)
            assert first < 20000 and all(zero[first:]), (first, len(zero), sum(zero))
            assert lifecycle("set", "/plant_node", "deactivate").returncode == 0
            # The samples up to the FOC's deactivation, the pause among them, are the reference run's: the pause
            # changed nothing.
            n = held + 150
            first = _joints(probe)[:n]
            seconds = float(math.ceil(n / 1000))  # a reference run long enough (1 kHz position samples)
            ref = {k: v[:n] for k, v in run_reference(make_setup("adaptive", "nominal"), seconds).items()
                   if k in ("time", "crank_angle", "slider_position")}
            assert len(first) == n
            np.testing.assert_array_equal(first[:, 0] * 1e-9, ref["time"])
            assert np.array_equal(first[:, 1], ref["crank_angle"]) and np.array_equal(first[:, 2],
                                                                                      ref["slider_position"])
            # cleanup, configure, activate: a second run from t = 0 (the FOC active again), equal to the first.
            probe.messages["/joint_states"].clear()
            for node, transition in (("/plant_node", "cleanup"), ("/plant_node", "configure"),
                                     ("/foc_node", "activate"), ("/plant_node", "activate")):
                assert lifecycle("set", node, transition).returncode == 0, (node, transition)
            _wait_for(lambda: len(probe.messages["/joint_states"]) > n)
            second = _joints(probe)[:n]
            np.testing.assert_array_equal(second[:, 0] * 1e-9, ref["time"])
            assert np.array_equal(second[:, 1], ref["crank_angle"]) and np.array_equal(second[:, 2],
                                                                                      ref["slider_position"])
            # shutdown (the plant's by label, as `ros2 lifecycle set` sends it; the FOC's by id alone) ends each run.
            # No one listens to /run_report yet: each node waits for a listener (5 s at most) before its report
            # goes out, and meanwhile, finalized, it serves: hostile requests refused, answered.
            assert lifecycle("set", "/plant_node", "shutdown").stdout == "/plant_node: finalized\n"
            shutdown = Transition(id=Transition.TRANSITION_ACTIVE_SHUTDOWN)
            assert _call(probe, ChangeState, "/foc_node/change_state", ChangeState.Request(transition=shutdown)).success
            _hostile_requests(probe, [plant, foc], {"/plant_node": "finalized", "/foc_node": "finalized"})
            # A listener: the reports go out (the run ok) and each process exits 0 by itself.
            reports: list[RunReport] = []
            probe.node.create_subscription(RunReport, "/run_report", reports.append, REPORT_QOS)
            for proc in (plant, foc):
                proc.wait(timeout=30)
            assert (plant.returncode, foc.returncode) == (0, 0)
            _wait_for(lambda: {r.node for r in reports} >= {"plant_node", "foc_node"}, timeout=10.0)
            assert {r.node: r.status for r in reports} == {"plant_node": "ok", "foc_node": "ok"}
        finally:
            outputs = _stop_all(procs)
    assert all(p.returncode == 0 for p in procs), outputs
