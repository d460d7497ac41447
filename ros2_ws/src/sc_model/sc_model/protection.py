"""Protection of the drive, as industrial drives have it: latched faults, command watchdogs, current trip.

Pure functions and one small class, no ROS: the plant's power stage, the FOC and the
single-process reference loop use the same code. Stamps are integer nanoseconds of
simulated time (in real-time mode simulated time follows the wall clock).

    power stage  trips on an over-current (both modes) or when PWM commands stop for longer
                 than its watchdog (real time); while tripped it applies SAFE_DUTIES
    FOC          when current commands stop for longer than its watchdog, ramps iq* to zero
A trip latches: it is cleared only by an explicit reset, and a reset is refused until the
cause is gone (commands have returned, the current is back under the limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sc_model.kernel import kernel

# Fault codes, as sc_interfaces/DriveState defines them (a unit test holds the two equal).
FAULT_NONE = 0
FAULT_COMMAND_TIMEOUT = 1
FAULT_OVERCURRENT = 2

SAFE_DUTIES = (0.5, 0.5, 0.5)  # every phase at mid-bus: zero phase voltage (inverter.phase_voltages)


@dataclass
class FaultLatch:
    """A latched fault: ``code`` (0 = none), what caused it, and the stamp it tripped at [ns]."""

    code: int = FAULT_NONE
    reason: str = ""
    tripped_at: int | None = None

    @property
    def active(self) -> bool:
        """True while a fault is latched."""
        return self.code != FAULT_NONE

    def trip(self, code: int, reason: str, stamp_ns: int) -> bool:
        """Latch ``code``; True if this is a new fault (a latched fault is kept, not overwritten)."""
        if self.active:
            return False
        self.code, self.reason, self.tripped_at = code, reason, stamp_ns
        return True

    def clear(self) -> None:
        """Forget the fault (after the caller checked that its cause is gone)."""
        self.code, self.reason, self.tripped_at = FAULT_NONE, "", None


def command_overdue(stamp_ns: int, last_command_ns: int | None, timeout_ns: int) -> bool:
    """True when the last command (stamp ``last_command_ns``) is older than ``timeout_ns`` at ``stamp_ns``.

    Before the first command nothing is overdue: the watchdog arms on the first command.
    """
    return last_command_ns is not None and stamp_ns - last_command_ns > timeout_ns


@kernel
def peak_phase_current(i_abc: tuple[float, float, float]) -> float:
    """max(|i_a|, |i_b|, |i_c|) [A]."""
    return max(abs(i_abc[0]), abs(i_abc[1]), abs(i_abc[2]))


@kernel
def overcurrent(i_abc: tuple[float, float, float], limit: float) -> bool:
    """True when a phase current exceeds ``limit`` [A] (a non-finite current counts as exceeding)."""
    peak = peak_phase_current(i_abc)
    return not math.isfinite(peak) or peak > limit


def ramp_to_zero(value: float, rate: float, dt: float) -> float:
    """``value`` moved toward zero by ``rate`` [units/s] over ``dt`` [s], never past zero."""
    return math.copysign(max(abs(value) - rate * max(dt, 0.0), 0.0), value)

