"""The compiler of the model's per-step functions: numba's ``njit``, cached on disk.

A function decorated with :func:`kernel` is written in the subset of Python that numba
compiles (floats, tuples, NamedTuples, ``math``) and is one source for every caller: compiled
it runs ~25x faster in the plant's step (``make bench``), and its results equal the
interpreted function's bit for bit (no fast-math, no reassociation: ``NUMBA_DISABLE_JIT=1``
runs the same source interpreted; a unit test compares the two). The compiled code is cached
beside the source (or in the user's cache directory where that is not writable), so only the
first process after a build compiles (``make setup`` does it, a few seconds).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from numba import njit

F = TypeVar("F", bound=Callable)


def kernel(function: F) -> F:
    """Compile ``function`` with numba (nopython, IEEE semantics, cached); called like the function."""
    return njit(cache=True)(function)
