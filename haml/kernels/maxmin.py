"""Eq. 3, pure max-min: ``V = max_a min_o M[a, o]``, one-hot on the argmax (ties to the
lowest action). :class:`haml.solvers.MaxMin` is its batch; every compiled path calls
:func:`maxmin_one`.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def maxmin_one(x, A, O):
    """Eq. 3 on one flat matrix ``x (A*O,)``: value, argmax row (ties to the lowest) and
    whether an entry is not finite. The one definition every compiled path shares."""
    return maxmin_suggested_one(x, -1, A, O, 0.0, x)  # (no row suggested: x only read)


@numba.njit(cache=True, inline="always")
def maxmin_suggested_one(x, h, A, O, xi, margins):
    """:func:`maxmin_one` on eq. 5's scores of one state with a sparse heuristic, without
    writing them: ``x (A*O,)`` is Q, and row ``h`` gets ``+ xi * margins[o]`` (the sums of
    :func:`haml.kernels.tables.add_margins_one`, the same bits); ``h = -1``: none."""
    best = -np.inf
    arg = 0
    finite = True
    for a in range(A):
        worst = np.inf
        base = a * O
        for o in range(O):
            v = x[base + o]
            if a == h:
                v += xi * margins[o]
            if not np.isfinite(v):
                finite = False
            if v < worst:
                worst = v
        if worst > best:
            best = worst
            arg = a
    return best, arg, finite


@numba.njit(cache=True)
def maxmin_batch(m):
    n, A, O = m.shape
    mf = m.reshape(n, A * O)  # a flat inner axis indexes faster in numba
    value = np.empty(n)
    strategy = np.zeros((n, A))
    bad = -1
    for i in range(n):
        best, arg, finite = maxmin_one(mf[i], A, O)
        if not finite:
            bad = i
        value[i] = best
        strategy[i, arg] = 1.0
    return value, strategy, bad
