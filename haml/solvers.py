"""Stage-game solvers: the value and the row player's maximin strategy of matrix games.

Every solver takes a batch of payoff matrices ``(N, A, O)`` (payoff to the row player,
who maximises) and returns ``value (N,)`` and ``strategy (N, A)``, a row of the simplex
that guarantees ``value`` against every column:

    V = max_{pi in Pi(A)} min_o sum_a pi_a M[a, o]            (eq. 2)

``MaxMin`` restricts ``pi`` to pure strategies (eq. 3); it is exact when the row player
or the column player has a single effective action, as in every state of an alternating
game. A failure raises :class:`SolverError`; no solver returns None or falls back.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import attrs
import numba
import numpy as np

__all__ = ["MaxMin", "SolverError", "StageSolver", "check_payoffs"]


class SolverError(RuntimeError):
    """A stage-game solver could not solve a matrix; carries the matrix and the status."""

    def __init__(self, message: str, matrix=None, status=None):
        super().__init__(message)
        self.matrix = None if matrix is None else np.array(matrix)
        self.status = status


@runtime_checkable
class StageSolver(Protocol):
    """Solves a batch of zero-sum matrix games.

    ``solve(payoffs)`` with ``payoffs`` of shape ``(N, A, O)`` returns
    ``(value (N,), strategy (N, A))``: the row player's value and a maximin strategy.
    """

    def solve(self, payoffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def check_payoffs(payoffs) -> np.ndarray:
    """Validate a batch of payoff matrices at a public boundary; returns float64 (N, A, O)."""
    m = np.asarray(payoffs, dtype=np.float64)
    if m.ndim != 3 or 0 in m.shape[1:]:
        raise ValueError(f"payoffs must have shape (N, A, O) with A, O >= 1, got {m.shape}")
    if not np.all(np.isfinite(m)):
        bad = np.argwhere(~np.isfinite(m))[0]
        raise ValueError(
            f"payoffs must be finite, got {m[tuple(bad)]!r} at [n, a, o] = {bad.tolist()}")
    return m


@numba.njit(cache=True)
def _maxmin(m):
    n, A, O = m.shape
    value = np.empty(n)
    strategy = np.zeros((n, A))
    bad = -1
    for i in range(n):
        best = -np.inf
        arg = 0
        for a in range(A):
            worst = np.inf
            for o in range(O):
                x = m[i, a, o]
                if not np.isfinite(x):
                    bad = i
                if x < worst:
                    worst = x
            if worst > best:
                best = worst
                arg = a
        value[i] = best
        strategy[i, arg] = 1.0
    return value, strategy, bad


@attrs.frozen
class MaxMin:
    """Pure max-min, eq. 3: ``V = max_a min_o M[a, o]``, strategy one-hot on the argmax.

    Ties go to the lowest action index. Exact (equal to the LP value of eq. 2) when the
    matrix has identical rows or identical columns, i.e. in alternating states.
    """

    def solve(self, payoffs):
        """Value ``(N,)`` and pure maximin strategy ``(N, A)`` of ``payoffs (N, A, O)``."""
        m = np.ascontiguousarray(payoffs, dtype=np.float64)
        if m.ndim != 3:
            check_payoffs(m)
        value, strategy, bad = _maxmin(m)
        if bad >= 0:
            check_payoffs(m)  # names the offending entry
        return value, strategy
