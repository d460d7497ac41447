"""Spinning the launcher's own node until something happened."""

from __future__ import annotations

import time
from collections.abc import Callable


def spin_for(executor, done: Callable[[], bool], timeout: float) -> None:
    """Spin ``executor`` until ``done()`` or ``timeout`` [s] of wall time have passed."""
    deadline = time.monotonic() + timeout
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
