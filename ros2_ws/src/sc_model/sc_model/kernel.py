"""The compiler of the model's per-step functions: numba's ``njit``, cached on disk.

A function decorated with :func:`kernel` is written in the subset of Python that numba
compiles (floats, tuples, NamedTuples, ``math``) and is one source for every caller: compiled
it runs ~25x faster in the plant's step (``make bench``), and its results equal the
interpreted function's bit for bit (no fast-math, no reassociation: ``NUMBA_DISABLE_JIT=1``
runs the same source interpreted; a unit test compares the two). The compiled code is cached
beside the source (or in the user's cache directory where that is not writable), so only the
first process after a build compiles (``make setup`` does it, a few seconds). numba checks a cached
kernel against its own source file only, not against the kernels it calls from other files, so
``make setup`` deletes every cache when it rebuilds (a stale caller would run a callee's old code).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, TypeVar

import numpy as np
from numba import config as numba_config
from numba import njit

F = TypeVar("F", bound=Callable)


def kernel(function: F) -> F:
    """Compile ``function`` with numba (nopython, IEEE semantics, cached); called like the function."""
    return njit(cache=True)(function)


def pack(values: NamedTuple) -> np.ndarray:
    """A NamedTuple of numbers as a one-element structured array with the same fields.

    Passing a NamedTuple to a compiled kernel costs ~0.3 us per field here (numba types every call's
    arguments), an array ~0.3 us in all; inside, ``packed[0]`` has the same fields as attributes, so a
    kernel written for the NamedTuple reads it unchanged. Interpreted (``NUMBA_DISABLE_JIT=1``) it is a
    record array, whose elements have their fields as attributes too.
    """
    kinds = {bool: np.bool_, int: np.int64, float: np.float64}
    dtype = np.dtype([(name, kinds[type(value)]) for name, value in zip(values._fields, values, strict=True)])
    packed = np.array([tuple(values)], dtype=dtype)
    return packed.view(np.recarray) if numba_config.DISABLE_JIT else packed
