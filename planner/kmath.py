"""The planner kernels' guarded math: the same answer compiled and interpreted.

A kernel's reference is its own source run with numba's JIT disabled (``planner.kernel``), and
there ``math.sqrt`` of a negative number raises ValueError (and ``math.exp`` of a large one
OverflowError) where the compiled kernel returns NaN (inf). Every root (exponential) of an
argument that is not a sum of squares (a bounded one) goes through ``sqrt`` (``exp``) here,
so both runs give NaN (inf) and the kernel's own non-finite checks report it. A sum of squares
is never negative and ``math.sqrt(nan)`` is NaN in both runs: those stay ``math.sqrt``.
"""

from __future__ import annotations

import math

from numba import njit

from .kernel_layout import INNER

EXP_MAX = 709.782712893384  # log of the largest float: math.exp overflows above it


@njit(**INNER)
def sqrt(x):
    """math.sqrt(x) for x >= 0 (-0.0 included); NaN for a negative or NaN x."""
    return math.sqrt(x) if x >= 0.0 else math.nan


@njit(**INNER)
def exp(x):
    """math.exp(x); inf above EXP_MAX (NaN for a NaN x, as math.exp)."""
    return math.exp(x) if not x > EXP_MAX else math.inf
