"""The step schedule shared by the plant node, the controllers and the reference loop (no ROS).

Simulated time is kept as integer nanoseconds, t_k = k * Tc, so stamps are exact and every
process computes the same float seconds from them (:func:`seconds`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

NS_PER_S = 1_000_000_000


def seconds(stamp_ns: int) -> float:
    """Stamp [ns] -> time [s]; the one conversion every process uses."""
    return stamp_ns * 1e-9


@dataclass(frozen=True)
class StepSchedule:
    """Current-loop steps and which of them are position-loop and /clock ticks."""

    current_loop_rate: float  # 1/Tc [Hz]
    position_loop_rate: float  # [Hz]
    clock_rate: float  # [Hz]

    def __post_init__(self) -> None:
        for name in ("current_loop_rate", "position_loop_rate", "clock_rate"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if abs(NS_PER_S / self.current_loop_rate - round(NS_PER_S / self.current_loop_rate)) > 1e-6:
            raise ValueError(f"current_loop_rate {self.current_loop_rate} Hz must give a whole number of ns")
        for name in ("position_loop_rate", "clock_rate"):
            ratio = self.current_loop_rate / getattr(self, name)
            if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
                raise ValueError(
                    f"{name} ({getattr(self, name)} Hz) must divide current_loop_rate ({self.current_loop_rate} Hz)"
                )

    @functools.cached_property
    def period_ns(self) -> int:
        """Tc [ns] (computed once: the nodes ask for it at every step)."""
        return round(NS_PER_S / self.current_loop_rate)

    @functools.cached_property
    def period(self) -> float:
        """Tc [s]."""
        return seconds(self.period_ns)

    @functools.cached_property
    def position_divider(self) -> int:
        """Current-loop steps per position-loop step."""
        return round(self.current_loop_rate / self.position_loop_rate)

    @functools.cached_property
    def clock_divider(self) -> int:
        """Current-loop steps per /clock message."""
        return round(self.current_loop_rate / self.clock_rate)

    def stamp_ns(self, k: int) -> int:
        """t_k [ns]."""
        return k * self.period_ns

    def is_position_tick(self, k: int) -> bool:
        """True when step k publishes /joint_states and expects a current command."""
        return k % self.position_divider == 0

    def is_clock_tick(self, k: int) -> bool:
        """True when step k publishes /clock."""
        return k % self.clock_divider == 0

    def steps_for(self, duration: float) -> int:
        """Number of current-loop steps covering ``duration`` [s]."""
        return round(duration * self.current_loop_rate)
