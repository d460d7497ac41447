"""Input ports: a node's stamped inputs, decoded, checked, counted and ordered by the runtime, not the node.

A :class:`StampedInput` takes the CDR bytes of one hot subscription and hands the node only what it
can use: ``on_sample(stamp_ns, *values)``. On the way it

    decodes       ``decode(bytes) -> (stamp_ns, *values)``; a malformed message is dropped ("malformed message")
    checks        ``problem(*values) -> reason | None`` (one plain function per port, the common case first: it
                  runs at 5 kHz); a reason drops the message with it
    orders        a stamp not newer than the last one taken is dropped ("stamp not newer than the last"), but
                  stamp 0 after others is a new run (a restarted plant): ``on_new_run()`` first, then the sample;
                  or, with ``admit(stamp_ns) -> reason | None``, that rule instead (the time master's pacing:
                  in lock-step only the stamp of the step waited for)
    counts        every message taken (Counts.received) and every drop with its reason (Counts.drop)

so that a node implements its reaction to a sample, not the protocol.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from sc_runtime.cdr import CdrError
from sc_runtime.reports import Counts


class StampedInput:
    """One stamped input of a node (see the module docstring). ``last`` is the stamp [ns] of the last sample taken
    (None before the first, and again after :meth:`forget`)."""

    __slots__ = ("topic", "decode", "problem", "on_sample", "on_new_run", "admit", "counts", "last")

    def __init__(self, counts: Counts, topic: str, decode: Callable[[bytes], tuple], problem: Callable[..., str | None],
                 on_sample: Callable[..., None], on_new_run: Callable[[], None] | None = None,
                 admit: Callable[[int], str | None] | None = None) -> None:
        self.counts = counts
        self.topic = topic
        self.decode = decode
        self.problem = problem
        self.on_sample = on_sample
        self.on_new_run = on_new_run
        self.admit = admit
        self.last: int | None = None

    def forget(self) -> None:
        """A new run: the next sample may have any stamp."""
        self.last = None

    def __call__(self, data: bytes) -> None:
        """Take one message (the hot subscription's callback)."""
        try:
            decoded = self.decode(data)
        except (CdrError, struct.error, ValueError):
            self.counts.drop(self.topic, "malformed message")
            return
        reason = self.problem(*decoded)
        if reason is not None:
            self.counts.drop(self.topic, reason)
            return
        stamp = decoded[0]
        if self.admit is not None:
            reason = self.admit(stamp)
            if reason is not None:
                self.counts.drop(self.topic, reason)
                return
        elif self.last is not None and stamp <= self.last:
            if stamp != 0 or self.on_new_run is None:
                self.counts.drop(self.topic, "stamp not newer than the last")
                return
            self.on_new_run()  # the first sample of a new run (a restarted plant)
        self.counts.received[self.topic] += 1
        self.last = stamp
        self.on_sample(*decoded)
