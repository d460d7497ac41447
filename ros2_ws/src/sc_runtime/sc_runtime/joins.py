"""How a node that follows the time master meets its inputs, in lock-step or in real time.

    foc_node      how a drive sample meets its current command (:class:`LockstepJoin`: a sample at a position
                  tick waits for the command with its stamp; :class:`RealtimeJoin`: at once with the command in
                  force; in both the link's delay line and the command watchdog decide which, sc_model.link)
    controller    what it knows of the drive's faults (:class:`DriveFaultListener` from /diagnostics in real
                  time; :class:`NoDriveFaults` in lock-step, whose runs keep to their samples alone)

The node's ``lockstep`` parameter picks them (:func:`join_for`, :func:`drive_faults_for`); the nodes have no branch
on it. The time master's own pacing is sc_runtime.pacing.
"""

from __future__ import annotations

import time

from sc_runtime.cdr import CdrError, decode_diagnostic_array
from sc_runtime.pacing import LOCKSTEP_ATTRIBUTION_TIMEOUT, ranked
from sc_runtime.topics import TOPIC_DIAGNOSTICS


class LockstepJoin:
    """The current loop's join of its two inputs in lock-step (sc_runtime.lockstep): a sample at a position tick
    waits for the command with its stamp (a wait with a wall-clock timeout); every other sample is answered at
    once with the command in force (the link's: sc_model.link). A sample the link loses is no position tick here:
    the controller does not answer it."""

    attribution_timeout = LOCKSTEP_ATTRIBUTION_TIMEOUT

    def __init__(self, node, command_timeout: float, describe) -> None:
        self.wait = node.create_wait(command_timeout, describe)
        self.held: tuple | None = None  # (stamp [ns], *the sample) waiting for its command
        self.waits, self.longest_wait = 0, 0.0  # waits for a command, the longest [s]

    def sample(self, stamp_ns: int, position_tick: bool, command_stamp: int | None, sample: tuple) -> bool:
        """A sample taken: True to answer it now, False while it waits (held) for its command."""
        if position_tick and command_stamp != stamp_ns:
            self.held = (stamp_ns, *sample)
            self.wait.arm()
            self.waits += 1
            return False
        return True

    def command(self, stamp_ns: int) -> tuple | None:
        """A command taken: the held sample it answers (to answer now), or None."""
        if self.held is None or self.held[0] != stamp_ns:
            return None
        self.longest_wait = max(self.longest_wait, time.monotonic() - self.wait.since)
        return self.release()

    def release(self) -> tuple | None:
        """The held sample, if any, to answer now (the wait ends)."""
        held, self.held = self.held, None
        self.wait.disarm()
        return held

    def awaited_stamp(self) -> int:
        """The stamp [ns] waited for (0 if none)."""
        return self.held[0] if self.held else 0

    def diagnostic_values(self) -> dict[str, object]:
        return {"lock-step: waits for a current command": self.waits,
                "lock-step: longest wait [ms]": self.longest_wait * 1e3}

    def metrics(self) -> dict[str, float]:
        return {}


class RealtimeJoin:
    """The current loop's join in real time: every sample answered at once with the command in force (the link's:
    sc_model.link, under the command watchdog).

    It also measures the controller's link on the drive's own clock: from a position tick's sample reaching the
    current loop to the receipt of the command answering it (the joints' way out to the controller, its law, the
    command's way back), p50 / p99 / max [s] over the run (its metrics) and over the last /diagnostics period (its
    diagnostic values: the whole run's, sorted every second, held the real-time loop for milliseconds late in a run)."""

    attribution_timeout = 0.0

    def __init__(self, node, command_timeout: float, describe) -> None:  # noqa: ARG002
        self.held = None
        self._ticks: dict[int, float] = {}  # a position tick's stamp [ns] -> when its sample came [s, monotonic]
        self.link_latencies: list[float] = []  # [s]
        self._diagnosed = 0  # how many of them the last diagnostic values covered

    def sample(self, stamp_ns: int, position_tick: bool, command_stamp: int | None, sample: tuple) -> bool:  # noqa: ARG002
        if position_tick:
            self._ticks[stamp_ns] = time.perf_counter()
        return True

    def command(self, stamp_ns: int) -> None:
        came = self._ticks.pop(stamp_ns, None)
        if came is not None:
            self.link_latencies.append(time.perf_counter() - came)
        if len(self._ticks) > 8:  # ticks no command answered (a lost controller, a newer answer first)
            self._ticks = {s: t for s, t in self._ticks.items() if s > stamp_ns}
        return None

    def release(self) -> None:
        return None

    def awaited_stamp(self) -> int:
        return 0

    def diagnostic_values(self) -> dict[str, object]:
        recent = self.link_latencies[self._diagnosed:]
        self._diagnosed = len(self.link_latencies)
        return {f"controller link latency {name}, last period [us]": value * 1e6
                for name, value in _quantiles(recent).items()}

    def metrics(self) -> dict[str, float]:
        return {f"controller_link_{name}": value for name, value in _quantiles(self.link_latencies).items()}


def _quantiles(values: list[float]) -> dict[str, float]:
    """p50, p99 and max of ``values`` (nearest rank; none of an empty list)."""
    if not values:
        return {}
    ordered = sorted(values)  # (once for all three)
    return {"p50": ranked(ordered, 0.5), "p99": ranked(ordered, 0.99), "max": ordered[-1]}


def join_for(node, lockstep: bool, command_timeout: float, describe):
    """The current loop's join the ``lockstep`` parameter names (LockstepJoin or RealtimeJoin)."""
    return (LockstepJoin if lockstep else RealtimeJoin)(node, command_timeout, describe)


class DriveFaultListener:
    """Real time: the drive's latched faults, from its nodes' /diagnostics (1 Hz, and at once on a change: not a
    5 kHz topic). While one is latched the drive does not apply the controller's command (its estimates hold).
    A hot subscription, taken by the runtime within a millisecond (through rclpy's executor, served every 50 ms
    behind /clock, the news of a trip took ~0.4 s here, and gamma_hat wound up to 4 A meanwhile)."""

    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from sc_runtime.qos import DIAGNOSTICS_QOS

        prefix = node.get_namespace().rstrip("/")
        self._drive_nodes = {f"{prefix}/{name}".lstrip("/") for name in ("plant_node", "foc_node")}
        self.faulted: set[str] = set()  # the drive's nodes with a latched fault
        self._counts = node.counts
        node.create_hot_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, self._on_data, DIAGNOSTICS_QOS)

    def _on_data(self, data: bytes) -> None:
        """Keep which of the drive's nodes has a latched fault (its status's ``fault`` value not 0)."""
        try:
            _, statuses = decode_diagnostic_array(data)  # (rclpy's conversion: ~0.1 ms, two periods late)
        except CdrError as error:
            self._counts.drop(TOPIC_DIAGNOSTICS, str(error))
            return
        for status in statuses:
            if status.name in self._drive_nodes:
                fault = next((value for key, value in status.values if key == "fault"), "0")
                (self.faulted.add if fault != "0" else self.faulted.discard)(status.name)


class NoDriveFaults:
    """Lock-step keeps to its samples alone, so that a run is the same whatever the timing of /diagnostics: the
    drive's faults are not listened to."""

    faulted: frozenset[str] = frozenset()


def drive_faults_for(node, lockstep: bool):
    """What the position controller knows of the drive's faults, as the ``lockstep`` parameter names it."""
    return NoDriveFaults() if lockstep else DriveFaultListener(node)
