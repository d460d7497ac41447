"""The time master's pacing: when the plant advances a period, in lock-step or on the wall clock.

The plant node implements the period (:class:`TimeMaster`: ``advance(duties)`` integrates [t_k, t_k+1) and
publishes sample k+1, ``end()`` ends the run) and hands every checked command to its pacing; the pacing decides
when a period is done and with which command. The node chooses none of it: :func:`pacing_for` gives the one its
``lockstep`` parameter names.

    lock-step   (:class:`LockstepPacing`, sc_runtime.lockstep) the command answering sample k (stamp t_k) advances
                the plant; any other stamp is dropped; a wait with a wall-clock timeout ends the run if it does
                not come. Inactive (the power stage disabled), the simulation holds: an answer that comes
                meanwhile is applied at the next activation.
    real time   (:class:`RealtimePacing`) a paced timer of the runtime advances the plant at every period's
                wall-clock deadline with the newest command (a stamp from the future or not newer than the
                newest is dropped); behind schedule, after a stall of its process, it catches up step by step.
                The command watchdog trips the drive when commands stop for longer than ``watchdog`` [s] while
                the plant runs; inactive, the plant runs on with zero voltage and the watchdog does not count.
"""

from __future__ import annotations

import time
from typing import Protocol

from sc_model.protection import SAFE_DUTIES
from sc_model.timing import StepSchedule, seconds

# Lock-step: a command of a writer the graph has not attributed yet is held this long [s] (real time: dropped).
LOCKSTEP_ATTRIBUTION_TIMEOUT = 0.5
STALL_GAP = 0.002  # [s] between two deadlines served: the process did not run (the machine stalled it)
# Real time: the deadlines start FIRST_COMMAND_SETTLE after sample 0's first command, once the loop has gone round a
# few times (the serving that started the plant, a recorder's first batches: the start-up's messages and each topic's
# declaration at its first sample, 2-5 ms here, were 15-25 periods late at every start), or FIRST_COMMAND_WAIT after
# sample 0 without one [s].
FIRST_COMMAND_SETTLE = 0.01
FIRST_COMMAND_WAIT = 0.1

Duties = tuple[float, float, float]


class TimeMaster(Protocol):
    """What a pacing drives (plant_node)."""

    k: int  # the sample published last
    last_step: int | None  # the run ends at this step (None: when stopped)
    schedule: StepSchedule
    power_enabled: bool  # the lifecycle state is active
    run_begun: bool  # sample 0 of the run is out
    finished: bool

    def advance(self, duties: Duties) -> None:
        """Hold ``duties`` over [t_k, t_k+1), integrate, publish sample k+1."""

    def end(self) -> None:
        """The run's last step is done."""


def percentile(values: list[float], q: float) -> float:
    """The ``q``-quantile (0..1) of ``values``, nearest rank."""
    return ranked(sorted(values), q)


def ranked(ordered: list[float], q: float) -> float:
    """The ``q``-quantile (0..1) of the sorted ``ordered``, nearest rank."""
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


class LockstepPacing:
    """Lock-step: the command answering sample k advances the plant (see the module docstring)."""

    mode = "lock-step"
    attribution_timeout = LOCKSTEP_ATTRIBUTION_TIMEOUT

    def __init__(self, node, step_timeout: float, describe) -> None:
        self.node = node
        self.wait = node.create_wait(step_timeout, describe)
        self._held: Duties | None = None  # inactive: the answer that came meanwhile
        # Wall time from publishing /drive/state(t_k) to taking /drive/pwm_command(t_k) [s], at plain steps
        # (plant -> FOC -> plant) and at position ticks (with the controller's round trip).
        self.exchange_latencies: dict[bool, list[float]] = {False: [], True: []}
        self._published_at = 0.0
        self._diagnosed = 0

    def begin(self) -> None:
        """Sample 0 is out: wait for its answer."""
        self.wait.arm()

    def published(self, stamp_ns: int) -> None:  # noqa: ARG002
        """Sample ``stamp_ns`` went out now."""
        self._published_at = time.perf_counter()

    def admit(self, stamp_ns: int) -> str | None:
        """Why a command stamped ``stamp_ns`` [ns] is dropped (not the answer to the sample waited for), or None."""
        node = self.node
        if node.finished:
            return "the run is over"
        if stamp_ns != node.schedule.stamp_ns(node.k) or not node.run_begun:
            return "stamp is not the step waited for"
        return None

    def command(self, stamp_ns: int, duties: Duties) -> None:  # noqa: ARG002
        """The answer to sample k: the next period (held while inactive)."""
        node = self.node
        if not node.power_enabled:
            self._held = duties  # applied at the next activation
            return
        self.exchange_latencies[node.schedule.is_position_tick(node.k)].append(
            time.perf_counter() - self._published_at)
        self._step(duties)

    def _step(self, duties: Duties) -> None:
        """The answer to sample k: advance and wait for the next one, or, after the last sample, end."""
        self.wait.disarm()
        node = self.node
        if node.k == node.last_step:
            node.end()
            return
        node.advance(duties)
        self.wait.arm()

    def resume(self) -> None:
        """Active again: the answer held meanwhile is applied, or the wait goes on."""
        held, self._held = self._held, None
        if held is not None:
            self._step(held)
        else:
            self.wait.arm()

    def pause(self) -> None:
        """Inactive: the simulation holds."""
        self.wait.disarm()

    def cleanup(self) -> None:
        """The run forgotten."""
        self.wait.disarm()
        self._held = None

    def fault_cause(self) -> str | None:
        """Why a reset of the drive must wait, as far as the commands go: never in lock-step."""
        return None

    def diagnostic_values(self) -> dict[str, object]:
        exchanges = self.exchange_latencies[False][self._diagnosed:]
        self._diagnosed = len(self.exchange_latencies[False])
        return {"lock-step: longest wait for a PWM command [ms]": max(exchanges, default=0.0) * 1e3}

    def metrics(self, wall_time: float) -> dict[str, float]:  # noqa: ARG002
        out = {}
        for tick, name in ((False, "exchange"), (True, "exchange_position_tick")):
            if self.exchange_latencies[tick]:
                out[f"{name}_p50"] = percentile(self.exchange_latencies[tick], 0.5)
                out[f"{name}_p99"] = percentile(self.exchange_latencies[tick], 0.99)
        return out


class RealtimePacing:
    """Real time: the plant advances at every period's wall-clock deadline with the newest command."""

    mode = "real time"
    attribution_timeout = 0.0

    def __init__(self, node, watchdog: float, trip) -> None:
        self.node = node
        self.watchdog = watchdog  # [s] of the plant's running without a command
        self.trip = trip  # trip(reason, stamp_ns): the command watchdog's fault
        self.timer = node.create_paced_timer(node.schedule.period, self._on_deadline)
        self._publish_wall: dict[int, float] = {}
        # Command latency [s]; missed deadlines (steps done more than a period after their deadline), those of them
        # in the recovery from a stall of the process (a gap of more than STALL_GAP between two deadlines served);
        # steps integrated without the answer to their own sample; the oldest command at a deadline [ns].
        self.latencies: list[float] = []
        self.missed_deadlines = 0
        self.missed_in_stalls = 0
        self.commands_late = 0
        self.max_lateness = 0.0
        self.lateness = 0.0  # of the last deadline served [s]: how far behind its clock the plant is
        self.command_age_max = 0
        self.start_delay = 0.0  # [s] from sample 0 to the deadlines' start
        self._in_stall = False
        self._forget()

    def _forget(self) -> None:
        self.duties = SAFE_DUTIES  # the newest command (zero voltage until the first)
        self._latest: tuple[int, Duties] | None = None
        self._publish_wall.clear()
        self._first_command = False  # the deadlines wait for it (after a begin)
        self._running_since_command = 0.0  # wall time [s] the plant has run since the newest command
        self._command_came = 0  # the plant's sample (its k) when the newest command arrived
        self._last_deadline: float | None = None  # monotonic time of the last deadline served

    def begin(self) -> None:
        """Sample 0 is out: the deadlines start after its first command (FIRST_COMMAND_WAIT at the latest)."""
        self._first_command = True
        self._begun = time.monotonic()
        self.start_delay = FIRST_COMMAND_WAIT
        self.timer.start(self._begun + FIRST_COMMAND_WAIT)

    def published(self, stamp_ns: int) -> None:
        """Sample ``stamp_ns`` went out now (the command latency counts from here)."""
        self._publish_wall[stamp_ns] = time.perf_counter()

    def admit(self, stamp_ns: int) -> str | None:
        """Why a command stamped ``stamp_ns`` [ns] is dropped (from the future, or not newer than the newest), or
        None."""
        node = self.node
        if node.finished:
            return "the run is over"
        if stamp_ns > node.schedule.stamp_ns(node.k) or (self._latest is not None and stamp_ns <= self._latest[0]):
            return "stamp from the future or not newer than the last"
        return None

    def command(self, stamp_ns: int, duties: Duties) -> None:
        """The newest command: applied from the next deadline on."""
        if self._first_command:  # the loop has gone round: the deadlines start soon
            self._first_command = False
            origin = time.monotonic() + FIRST_COMMAND_SETTLE
            self.start_delay = origin - self._begun
            self.timer.start(origin)
        self._latest = (stamp_ns, duties)
        self._running_since_command = 0.0
        self._command_came = self.node.k  # (its stamp only at a trip)
        sent = self._publish_wall.pop(stamp_ns, None)
        if sent is not None:
            self.latencies.append(time.perf_counter() - sent)

    def _on_deadline(self, n: int, lateness: float) -> bool:
        """The wall-clock end of step k = n - 1: integrate [t_k, t_k+1) with the newest command.

        The command watchdog counts the wall time the plant has run since the newest command arrived; a gap
        between two deadlines longer than a period is the plant's own process not running (a stall of the
        machine) and counts as one period: commands trip the drive when they stop while the plant runs, not
        when the plant itself did not run. After a stall the runtime calls the late steps back to back until
        the plant has caught up (each with the newest command).
        """
        node = self.node
        now = time.monotonic()
        period = node.schedule.period
        if self._last_deadline is not None:
            gap = now - self._last_deadline
            self._running_since_command += min(gap, period)
            self._in_stall = (self._in_stall or gap > STALL_GAP) and lateness > period  # until caught up
        self._last_deadline = now
        self.lateness = lateness
        stamp_ns = node.schedule.stamp_ns(node.k)
        if lateness > period:
            self.missed_deadlines += 1
            self.missed_in_stalls += self._in_stall
            self.max_lateness = max(self.max_lateness, lateness)
        latest = self._latest
        if latest is None or latest[0] != stamp_ns:
            self.commands_late += 1
        if not node.power_enabled:  # the power stage disabled: zero voltage, no watchdog
            self.duties = SAFE_DUTIES
            self._running_since_command = 0.0
        elif latest is not None:
            self.duties = latest[1]
            self.command_age_max = max(self.command_age_max, stamp_ns - latest[0])
            if self._running_since_command > self.watchdog:
                came = seconds(node.schedule.stamp_ns(self._command_came))
                self.trip(f"no PWM command for more than {self.watchdog * 1e3:g} ms of running (last answered "
                          f"{seconds(latest[0]):.4f} s, came at {came:.4f} s"
                          f"{self._caught_up(stamp_ns)}): zero voltage", stamp_ns)
        if node.k == node.last_step:
            node.end()
            return True
        if n % 1000 == 0:
            stale = [s for s in self._publish_wall if s < stamp_ns - 100 * node.schedule.period_ns]
            for s in stale:
                del self._publish_wall[s]
        node.advance(self.duties)
        return True

    def _caught_up(self, stamp_ns: int) -> str:
        """What of the simulated time since the newest command came the plant did not run in wall time (steps run
        back to back after a stall or a late period: the watchdog counts a gap of at most one period), said, or ""."""
        caught_up = seconds(stamp_ns - self.node.schedule.stamp_ns(self._command_came)) - self._running_since_command
        return f"; {caught_up * 1e3:.1f} ms of simulated time caught up meanwhile" if caught_up >= 1e-3 else ""

    def resume(self) -> None:
        """Active again: the watchdog counts from now."""
        self._running_since_command = 0.0

    def pause(self) -> None:
        """Inactive: the plant runs on with zero voltage."""

    def cleanup(self) -> None:
        """The run forgotten: no deadline until the next begin."""
        self.timer.stop()
        self._forget()

    def fault_cause(self) -> str | None:
        """Why a reset of the drive must wait, as far as the commands go."""
        if self._latest is None or self._running_since_command > self.watchdog:
            return "PWM commands have not returned"
        return None

    def diagnostic_values(self) -> dict[str, object]:
        return {"missed deadlines": self.missed_deadlines, "commands late": self.commands_late}

    def metrics(self, wall_time: float) -> dict[str, float]:
        out = {"missed_deadlines": float(self.missed_deadlines),
               "missed_deadlines_in_stalls": float(self.missed_in_stalls),
               "commands_late": float(self.commands_late), "max_lateness": self.max_lateness,
               "final_lateness": self.lateness,
               "command_age_max": seconds(self.command_age_max),
               "deadlines_start_delay": self.start_delay,
               "achieved_rate": self.node.k / (wall_time - self.start_delay) if wall_time > self.start_delay else 0.0}
        if self.latencies:
            out["latency_p50"] = percentile(self.latencies, 0.5)
            out["latency_p99"] = percentile(self.latencies, 0.99)
            out["latency_max"] = max(self.latencies)
        return out


def pacing_for(node, lockstep: bool, step_timeout: float, describe, watchdog: float, trip):
    """The pacing the time master's ``lockstep`` parameter names (see the module docstring)."""
    return LockstepPacing(node, step_timeout, describe) if lockstep else RealtimePacing(node, watchdog, trip)

