"""The processes' timers are precise: the kernel's timer slack of the calling thread set to TIMER_SLACK_NS."""

import ctypes

from sc_runtime.process import TIMER_SLACK_NS, precise_timers

PR_GET_TIMERSLACK = 30


def test_precise_timers_sets_the_threads_timer_slack():
    libc = ctypes.CDLL(None)
    assert precise_timers() is True
    assert libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0) == TIMER_SLACK_NS == 1  # (the kernel's default: 50 000 ns)
