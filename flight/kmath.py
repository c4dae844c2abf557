"""Scalar helpers of the flight's kernels whose result is the same compiled and interpreted.

Compiled (numba, ``error_model="numpy"``) ``math.sqrt(-1)``, ``math.asin(2)``, ``math.cos(inf)``
and ``x / 0`` return NaN or an infinity; interpreted (``NUMBA_DISABLE_JIT=1``) Python raises.
Each helper here returns the compiled result in both modes (the IEEE one), and equals the plain
operation wherever that is defined. ``math.hypot`` is left as it is: it raises nothing, but
interpreted it is CPython's own algorithm, compiled libm's, which may differ by an ulp.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["asin", "clip", "cos", "quot", "sin", "sqrt"]

_OPTS = dict(error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)


@njit(**_OPTS)
def clip(x, lo, hi):
    """np.minimum(np.maximum(x, lo), hi), NaN kept."""
    if x < lo:
        x = lo
    if x > hi:
        x = hi
    return x


@njit(**_OPTS)
def sqrt(x):
    """math.sqrt; NaN below 0."""
    return math.sqrt(x) if x >= 0.0 else math.nan


@njit(**_OPTS)
def asin(x):
    """math.asin; NaN outside [-1, 1]."""
    return math.asin(x) if -1.0 <= x <= 1.0 else math.nan


@njit(**_OPTS)
def cos(x):
    """math.cos; NaN at an infinity."""
    return math.cos(x) if x - x == 0.0 else math.nan


@njit(**_OPTS)
def sin(x):
    """math.sin; NaN at an infinity."""
    return math.sin(x) if x - x == 0.0 else math.nan


@njit(**_OPTS)
def quot(a, b):
    """a / b; at b = 0 the IEEE quotient (NaN for 0 / 0 and NaN / 0, else an infinity signed
    as a and b)."""
    if b != 0.0:
        return a / b
    if a != a or a == 0.0:
        return math.nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)
