"""Eq. 6: a heuristic function from a heuristic policy.

    H(s, a, o) = max_i Q(s, i, o) - Q(s, a, o) + eta   if a = pi^H(s),
                 0                                       otherwise.

With ``xi = 1`` the suggested action then scores ``max_i Q(s, i, o) + eta`` against every
opponent action ``o``, strictly above every other action's ``Q(s, a, o)``, so it is the
greedy (max-min) choice of eq. 5 wherever the policy suggests one, whatever Q is; and
``H`` is as small as can be while doing so (the paper's "as low as possible").
"""

from __future__ import annotations

import math

import attrs
import numba
import numpy as np

__all__ = ["PolicyHeuristic"]


@numba.njit(cache=True)
def _eq6(policy, states, m, eta):
    n, A, O = m.shape
    h = np.zeros((n, A, O))
    for b in range(n):
        a = policy[states[b]]
        if a < 0:
            continue
        for o in range(O):
            best = m[b, 0, o]
            for i in range(1, A):
                if m[b, i, o] > best:
                    best = m[b, i, o]
            h[b, a, o] = best - m[b, a, o] + eta
    return h


def _as_policy(value):
    p = np.asarray(value)
    if p.ndim != 1:
        raise ValueError(f"policy must be a 1-d array of shape (S,), got shape {p.shape}")
    if p.size and p.dtype.kind not in "iu":
        if p.dtype.kind == "f" and np.all(np.isfinite(p)) and np.all(p == np.round(p)):
            p = p.astype(np.int64)
        else:
            raise TypeError(f"policy must hold integer actions (-1 for none), got {p.dtype}")
    return np.ascontiguousarray(p, dtype=np.int64)


def _check_eta(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise TypeError(f"eta must be a real number, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"eta must be finite and >= 0, got {value!r}")


@attrs.frozen
class PolicyHeuristic:
    """Eq. 6 from a heuristic policy ``pi^H``.

    Parameters
    ----------
    policy : array of int, shape (S,)
        The suggested own action in each state of the compiled game, ``-1`` for none.
    n_actions : int
        The learner's number of actions ``A``; every suggestion must lie in ``[0, A)``.
    eta : float
        The margin of eq. 6 ("a small real value, usually 1"), ``>= 0``.
    n_states : int, optional
        If given, ``policy`` must have this length (the game's ``S``).

    ``values(states (B,), q (B, A, O))`` returns ``H (B, A, O)`` (eq. 6).
    """

    policy: np.ndarray = attrs.field(converter=_as_policy, eq=False)
    n_actions: int = attrs.field()
    eta: float = attrs.field(default=1.0, validator=_check_eta)
    n_states: int | None = attrs.field(default=None)

    def __attrs_post_init__(self):
        if isinstance(self.n_actions, bool) or not isinstance(self.n_actions, int | np.integer
                                                              ) or self.n_actions < 1:
            raise ValueError(f"n_actions must be a positive int, got {self.n_actions!r}")
        if self.n_states is not None and self.policy.shape != (self.n_states,):
            raise ValueError(f"policy must have shape ({self.n_states},) (one entry per state), "
                             f"got {self.policy.shape}")
        bad = (self.policy < -1) | (self.policy >= self.n_actions)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"policy actions must lie in [-1, {self.n_actions}), got "
                             f"{int(self.policy[i])} in state {i}")
        self.policy.setflags(write=False)

    @classmethod
    def for_game(cls, game, policy, player: int = 0, eta: float = 1.0) -> PolicyHeuristic:
        """Checked against ``game``: one entry per state, actions of ``player``'s range."""
        return cls(policy, game.n_actions[player], eta, game.n_states)

    def values(self, states, q):
        """``H (B, A, O)`` of eq. 6 at ``states (B,)`` given ``Q(s, ., .)`` as ``q (B, A, O)``."""
        return _eq6(self.policy, np.asarray(states, np.int64),
                    np.ascontiguousarray(q, dtype=np.float64), float(self.eta))
