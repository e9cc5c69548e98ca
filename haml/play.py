"""Two players, one game, a batch of sessions: play games and record their outcomes.

A player is anything with the :class:`Player` protocol: learners
(:class:`haml.learners.MinimaxLearner`) and fixed policies (:class:`UniformRandom`,
:class:`FixedPolicy`). Each sees the game from its own side: the second player gets its
own action first and the negated reward.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import attrs
import numba
import numpy as np

from haml.exploration import sample_strategy
from haml.game import TabularGame, _check_sessions, inverse_cdf
from haml.heuristic import Transition

__all__ = ["FixedPolicy", "Outcomes", "Player", "UniformRandom", "play"]


@runtime_checkable
class Player(Protocol):
    """A player of a batch of sessions, seeing the game from its own side."""

    def reset(self, n_sessions: int, rng) -> None:
        """Start ``n_sessions`` sessions."""
        ...

    def act(self, states: np.ndarray, rng) -> np.ndarray:
        """Own actions ``(B,)`` in the sessions' states ``(B,)``."""
        ...

    def observe(self, transition: Transition) -> None:
        """Learn (or not) from one step, seen from this player's side.

        A player whose class sets ``learns = False`` is not handed transitions at all.
        """
        ...


@attrs.frozen
class UniformRandom:
    """Every action with equal probability in every state (the paper's random opponent).

    Draws one uniform per session per step.
    """

    n_actions: int = attrs.field()
    name: str = "Random"
    #: play() need not hand it transitions
    learns = False

    @n_actions.validator
    def _check(self, attribute, value):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ValueError(f"n_actions must be a positive int, got {value!r}")

    @classmethod
    def for_game(cls, game: TabularGame, player: int) -> UniformRandom:
        """A uniform random player for ``player`` (0 or 1) of ``game``."""
        if player not in (0, 1):
            raise ValueError(f"player must be 0 or 1, got {player!r}")
        return cls(game.n_actions[player])

    def reset(self, n_sessions, rng):
        """Nothing to reset."""

    def act(self, states, rng):
        """Uniform actions ``(B,)``."""
        return _uniform_actions(rng.random((len(states),)), self.n_actions)

    def observe(self, transition):
        """A fixed policy does not learn."""


@attrs.frozen
class FixedPolicy:
    """A stationary policy ``probabilities (S, A)`` (or one per session, ``(B, S, A)``)."""

    probabilities: np.ndarray = attrs.field(converter=lambda p: np.asarray(p, np.float64),
                                            eq=False)
    name: str = "Fixed"
    #: play() need not hand it transitions
    learns = False

    def __attrs_post_init__(self):
        p = self.probabilities
        if p.ndim not in (2, 3):
            raise ValueError(f"probabilities must be (S, A) or (B, S, A), got {p.shape}")
        if not np.all(np.isfinite(p)) or np.any(p < 0) or not np.allclose(p.sum(-1), 1.0):
            raise ValueError("probabilities must be non-negative rows summing to 1")

    def reset(self, n_sessions, rng):
        """Check that a per-session policy matches the batch."""
        if self.probabilities.ndim == 3 and self.probabilities.shape[0] != n_sessions:
            raise ValueError(f"a per-session policy of {self.probabilities.shape[0]} sessions "
                             f"cannot play {n_sessions}")

    def act(self, states, rng):
        """Actions ``(B,)`` sampled from the policy in each state."""
        if self.probabilities.ndim == 2:
            strategy = self.probabilities[states]
        else:
            strategy = self.probabilities[np.arange(len(states)), states]
        return sample_strategy(strategy, rng.random((len(states),)))

    def observe(self, transition):
        """A fixed policy does not learn."""


@attrs.frozen
class Outcomes:
    """Per-session, per-game outcomes of :func:`play`, shapes ``(B, G)``.

    ``returns``: the first player's sum of rewards in the game (soccer: +goal reward
    when the first player scored, -goal reward when the second did, 0 for a draw).
    ``lengths``: the game's number of steps. ``terminated``: it ended in a terminal
    state (False: cut by the horizon).
    """

    returns: np.ndarray = attrs.field(eq=False)
    lengths: np.ndarray = attrs.field(eq=False)
    terminated: np.ndarray = attrs.field(eq=False)

    @property
    def winner(self) -> np.ndarray:
        """``+1`` the first player won the game, ``-1`` the second, ``0`` a draw: ``(B, G)``."""
        return np.sign(self.returns).astype(np.int8)

    @property
    def n_sessions(self) -> int:
        """``B``."""
        return self.returns.shape[0]

    @property
    def n_games(self) -> int:
        """``G``."""
        return self.returns.shape[1]

    @classmethod
    def concatenate(cls, parts) -> Outcomes:
        """Sessions of several runs side by side (along axis 0)."""
        parts = list(parts)
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("returns", "lengths", "terminated")))


@numba.njit(cache=True)
def _uniform_actions(u, n_actions):
    out = np.empty(u.shape[0], np.int64)
    for b in range(u.shape[0]):
        a = int(u[b] * n_actions)
        out[b] = a if a < n_actions else n_actions - 1
    return out


@numba.njit(cache=True)
def _truncation(t_game, terminal, horizon):
    n = t_game.shape[0]
    out = np.zeros(n, np.bool_)
    for b in range(n):
        t_game[b] += 1
        out[b] = (not terminal[b]) and horizon > 0 and t_game[b] >= horizon
    return out


@numba.njit(cache=True)
def _record(states, s2, u, initial_state, initial_cdf, r, terminal, truncated, active,
            t_game, acc, games, out_ret, out_len, out_term, n_games):
    """Book the step, start new games where one ended (a state drawn from the initial
    distribution with ``u``, as ``TabularGame.reset`` does), and return the number of
    sessions still due to play (``active`` is updated in place)."""
    n = states.shape[0]
    n_active = 0
    for b in range(n):
        acc[b] += r[b]
        if terminal[b] or truncated[b]:
            if active[b]:
                g = games[b]
                out_ret[b, g] = acc[b]
                out_len[b, g] = t_game[b]
                out_term[b, g] = terminal[b]
                games[b] = g + 1
            acc[b] = 0.0
            t_game[b] = 0
            states[b] = initial_state[inverse_cdf(initial_cdf, u[b])]
        else:
            states[b] = s2[b]
        active[b] = games[b] < n_games
        n_active += active[b]
    return n_active


def play(game: TabularGame, first: Player, second: Player, n_games: int, rng, *,
         n_sessions: int | None = None, reset_players: bool = True, progress=None,
         callback=None, callback_every: int = 1) -> Outcomes:
    """Play ``n_games`` games in every session of a batch; players learn as they go.

    Parameters
    ----------
    game : TabularGame
    first, second : Player
        The first and the second player; each sees its own side of every transition.
    n_games : int
        Games per session. Sessions step in lock-step; a session that has played its
        games idles (``Transition.active`` is False) until the others are done.
    rng : numpy.random.Generator or haml.streams.SessionStreams
        Every draw has the batch on its leading axis. With ``SessionStreams`` a session's
        outcomes do not depend on the batch it is played in.
    n_sessions : int, optional
        ``B``; defaults to ``rng.n_sessions`` for SessionStreams (required otherwise).
    reset_players : bool
        Call ``reset(B, rng)`` on both players first (False continues learning).
    progress : bool or None
        A progress bar (tqdm); None shows it only on a terminal.
    callback : callable, optional
        ``callback(first, second, sessions, games_done)`` whenever sessions (an int array)
        have just completed a multiple of ``callback_every`` games (``games_done``, an
        int array): to measure the players between matches, e.g.
        :class:`haml.monitors.EquilibriumRecorder`. It draws no random numbers.
    callback_every : int
        Games between calls (e.g. the games of a match).

    Returns
    -------
    Outcomes
        ``(B, n_games)`` arrays.
    """
    if not isinstance(game, TabularGame):
        raise TypeError(f"game must be a TabularGame, got {type(game).__name__}")
    if n_sessions is None:
        n_sessions = getattr(rng, "n_sessions", None)
        if n_sessions is None:
            raise ValueError("n_sessions is required when rng is a single Generator")
    B = _check_sessions(n_sessions)
    if isinstance(n_games, bool) or not isinstance(n_games, int | np.integer) or n_games < 1:
        raise ValueError(f"n_games must be a positive int, got {n_games!r}")
    for name, p in (("first", first), ("second", second)):
        if not isinstance(p, Player):
            raise TypeError(f"{name} must implement Player (reset, act, observe), got {p!r}")
    if isinstance(callback_every, bool) or not isinstance(callback_every, int | np.integer) \
            or callback_every < 1:
        raise ValueError(f"callback_every must be a positive int, got {callback_every!r}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {callback!r}")
    if reset_players:
        first.reset(B, rng)
        second.reset(B, rng)
    horizon = game.horizon or 0
    out_ret = np.zeros((B, n_games))
    out_len = np.zeros((B, n_games), np.int64)
    out_term = np.zeros((B, n_games), np.bool_)
    states = game.reset(B, rng)
    t_game = np.zeros(B, np.int64)
    acc = np.zeros(B)
    games = np.zeros(B, np.int64)
    bar = _progress_bar(progress, B * n_games, f"{_name(first)} vs {_name(second)}")
    done_before = 0
    step = 0
    active = np.ones(B, np.bool_)
    n_active = B
    initial_cdf = np.cumsum(game.initial_prob)
    first_learns = getattr(first, "learns", True)  # fixed policies say they do not
    second_learns = getattr(second, "learns", True)
    while n_active:
        a = first.act(states, rng)
        o = second.act(states, rng)
        s2, r, terminal = game.step(states, a, o, rng)
        truncated = _truncation(t_game, terminal, horizon)
        if first_learns:
            first.observe(Transition(states, a, o, r, s2, terminal, truncated, active))
        if second_learns:
            second.observe(Transition(states, o, a, -r, s2, terminal, truncated, active))
        u = rng.random((B,))  # the draw of game.reset, for the sessions whose game ended
        states, active = states.copy(), active.copy()  # the transitions keep their own
        before = games.copy() if callback is not None else None
        n_active = _record(states, s2, u, game.initial_state, initial_cdf, r, terminal,
                           truncated, active, t_game, acc, games, out_ret, out_len, out_term,
                           n_games)
        if callback is not None:
            due = np.flatnonzero((games != before) & (games % callback_every == 0))
            if due.size:
                callback(first, second, due, games[due])
        step += 1
        if bar is not None and step % 256 == 0:
            done = int(games.sum())
            bar.update(done - done_before)
            done_before = done
    if bar is not None:
        bar.update(int(games.sum()) - done_before)
        bar.close()
    return Outcomes(out_ret, out_len, out_term)


def _name(player) -> str:
    return getattr(player, "name", type(player).__name__)


def _progress_bar(progress, total, desc):
    if progress is False:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="game", disable=None if progress is None
                else not progress, leave=False)
