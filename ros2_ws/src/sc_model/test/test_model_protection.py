"""The drive's protection logic on its own: latch, watchdog arithmetic, over-current, ramp, safe duties."""

import math

import pytest
from sc_interfaces.msg import DriveState
from sc_model.inverter import phase_voltages
from sc_model.protection import (
    FAULT_COMMAND_TIMEOUT,
    FAULT_NONE,
    FAULT_OVERCURRENT,
    SAFE_DUTIES,
    FaultLatch,
    command_overdue,
    overcurrent,
    ramp_to_zero,
)


def test_fault_codes_are_the_messages():
    assert (FAULT_NONE, FAULT_COMMAND_TIMEOUT, FAULT_OVERCURRENT) == (
        DriveState.FAULT_NONE, DriveState.FAULT_COMMAND_TIMEOUT, DriveState.FAULT_OVERCURRENT)


def test_latch_keeps_the_first_fault_until_cleared():
    latch = FaultLatch()
    assert not latch.active
    assert latch.trip(FAULT_OVERCURRENT, "i > limit", 1_000)
    assert not latch.trip(FAULT_COMMAND_TIMEOUT, "later", 2_000)  # the first cause stays
    assert (latch.code, latch.reason, latch.tripped_at) == (FAULT_OVERCURRENT, "i > limit", 1_000)
    latch.clear()
    assert not latch.active and latch.reason == "" and latch.tripped_at is None


def test_safe_duties_give_zero_voltage():
    assert phase_voltages(*SAFE_DUTIES, 311.0) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(("now", "last", "timeout", "overdue"), [
    (1_000_000, None, 400_000, False),  # not armed before the first command
    (1_000_000, 600_000, 400_000, False),  # exactly the timeout: not yet
    (1_000_001, 600_000, 400_000, True),
    (600_000, 600_000, 0, False),
])
def test_command_overdue(now, last, timeout, overdue):
    assert command_overdue(now, last, timeout) is overdue


def test_overcurrent():
    assert not overcurrent((11.9, -6.0, -5.9), 12.0)
    assert not overcurrent((12.0, -6.0, -6.0), 12.0)
    assert overcurrent((6.0, -12.5, 6.5), 12.0)
    assert overcurrent((math.nan, 0.0, 0.0), 12.0)


def test_ramp_to_zero_never_overshoots():
    assert ramp_to_zero(5.0, 2000.0, 1e-3) == pytest.approx(3.0)
    assert ramp_to_zero(-5.0, 2000.0, 1e-3) == pytest.approx(-3.0)
    assert ramp_to_zero(1.0, 2000.0, 1e-3) == 0.0
    assert ramp_to_zero(-1.0, 2000.0, 1.0) == 0.0
    assert ramp_to_zero(2.0, 2000.0, -1.0) == 2.0  # a negative interval does not move it
