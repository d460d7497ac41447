"""The lock-step protocol between plant, FOC and position controller, in one place.

Step k, t_k = k Tc (integer nanoseconds, ``sc_model.timing``). Every wait is keyed on a stamp:

    plant       at start (every subscriber matched): publish sample 0
                on /drive/pwm_command(t_k) from foc_node: hold the duties over [t_k, t_k+1),
                integrate, k += 1, publish sample k:
                    /drive/state(t_k) [position_tick], at position ticks /joint_states(t_k),
                    at clock ticks /clock(t_k)
                WAIT /drive/pwm_command with stamp t_k
    controller  on /joint_states(t_k), unless the link loses it (sc_model.link):
                iq*(t_k) -> /drive/current_command(t_k), /controller/state(t_k)
    foc         on /drive/state(t_k): if position_tick, the link keeps the sample and no command stamped t_k yet,
                WAIT /drive/current_command with stamp t_k (from position_controller_node), into the link's
                delay line; duties from the command in force (the newest due by t_k) -> /drive/pwm_command(t_k)

A message whose stamp is not the one waited for is dropped and counted. A wait longer than
its wall-clock timeout ends the node's run with an error naming what it waited for and the
stamp (:class:`Wait`; the runtime checks the timeouts, no node sleeps). A node takes its hot
topics only once every subscriber it needs is matched (``Component.ready``), so no message of
a run is lost; the hot topics are transient-local, so what was sent before a late reader
matched is delivered from the writer's history. Real-time mode (lockstep false): nothing
waits, the plant steps on the wall clock (a paced timer of the runtime) with the latest command.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class LockstepTimeoutError(RuntimeError):
    """A lock-step wait passed its wall-clock timeout."""


class Wait:
    """One lock-step wait of a component: armed when it starts waiting, disarmed when answered.

    ``describe()`` says what is waited for (called only when the wait times out, so the hot path
    formats nothing). The runtime calls :meth:`overdue` when it has nothing to take.
    """

    __slots__ = ("timeout", "describe", "since")

    def __init__(self, timeout: float, describe: Callable[[], str]) -> None:
        self.timeout = timeout  # [s] of wall time
        self.describe = describe
        self.since: float | None = None  # monotonic time the wait was armed, None when not waiting

    def arm(self) -> None:
        """Start waiting (now)."""
        self.since = time.monotonic()

    def disarm(self) -> None:
        """The awaited message has arrived."""
        self.since = None

    def overdue(self, now: float) -> bool:
        """True when armed for longer than ``timeout`` at monotonic time ``now``."""
        return self.since is not None and now - self.since > self.timeout

    def error(self) -> str:
        """The error that ends the run of a component whose wait timed out."""
        return f"timed out after {self.timeout:g} s waiting for {self.describe()}"
