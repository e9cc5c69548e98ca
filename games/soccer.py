"""Littman's grid soccer (Littman 1994; section 5 of Bianchi, Ribeiro and Costa 2007).

Two players, A and B, play on a grid of 4 rows by 5 columns; rows and columns are counted
from 0 at the top-left corner. The ball is always held by one of them. Each player has
five actions, :data:`ACTIONS` = ``("N", "S", "E", "W", "stand")`` (indices 0 to 4)::

         0  1  2  3  4
     0   .  .  .  .  .
     1 [ .  .  .  A  . ]      A starts at (1, 3) and scores in the LEFT goal "[",
     2 [ .  B  .  .  . ]      B starts at (2, 1) and scores in the RIGHT goal "]".
     3   .  .  .  .  .

The goals are the two middle rows (:data:`GOAL_ROWS`, rows 1 and 2) beyond each end of
the board. A move by one player is executed as follows:

- A player holding the ball scores by carrying it out of the board into the goal it
  attacks: A by moving W from column 0 in row 1 or 2, B by moving E from column 4 in
  row 1 or 2. The goal ends the game (terminal) with reward ``+goal_reward`` to A when A
  scores, ``-goal_reward`` when B scores; every other move pays 0.
- Any other move off the board (no ball, a row outside the goal, the player's own goal)
  leaves the player where it is.
- A move into the opponent's cell does not happen, and the ball goes to the stationary
  player: the mover loses it if it had it.

Two move orders are offered (``moves=``):

``"alternating"`` (the paper's section 5)
    Possession at the start of a game is random (1/2 each); the holder moves first, then
    the players alternate. A state records the positions, the ball holder and whose turn
    it is; :meth:`SoccerRules.mover` is :data:`~haml.game.FIRST` or
    :data:`~haml.game.SECOND` and the other player's action is ignored. One game step is
    one player's move, so the default horizon of 50 steps is 25 moves per player.
``"simultaneous"`` (Littman 1994)
    Both players choose an action in every state (:data:`~haml.game.BOTH`); the two moves
    are executed in a random order (1/2 each), so a step has up to two outcomes. The first
    executed move may score, and then the second never happens. Possession at the start
    is random too (1/2 each).

A game longer than ``horizon`` steps (50 by default, the paper's "50 moves") is
truncated: a draw. The horizon is enforced by whoever plays the compiled game; the rules
only carry it (``SoccerRules.horizon``).

Every state of the compiled game is a :class:`SoccerState`: ``game.states[s]`` maps a
state id ``s`` back to the cells of A and B, the ball holder and the mover, and
:func:`soccer_state_fields` gives the same as arrays over all state ids.

Examples
--------
>>> game = soccer()
>>> game.n_states, game.n_actions, game.horizon
(1520, (5, 5), 50)
>>> soccer("simultaneous").n_states
760
>>> print(game.render(game.initial_state[0]))
     0  1  2  3  4
 0   .  .  .  .  .
 1 [ .  .  . (A) . ]
 2 [ .  B  .  .  . ]
 3   .  .  .  .  .
A scores in [ (left), B in ] (right); ball: A; to move: A
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple

import attrs
import numpy as np

from haml.game import BOTH, FIRST, SECOND, TabularGame, compile_game

__all__ = [
    "ACTIONS",
    "A_START",
    "B_START",
    "DEFAULT_GOAL_REWARD",
    "DEFAULT_HORIZON",
    "EAST",
    "GOAL_ROWS",
    "MOVES",
    "NORTH",
    "N_COLS",
    "N_ROWS",
    "PLAYER_A",
    "PLAYER_B",
    "SOUTH",
    "STAND",
    "WEST",
    "SoccerRules",
    "SoccerState",
    "soccer",
    "soccer_state_fields",
]

#: Board size: rows and columns, counted from 0 at the top-left corner.
N_ROWS, N_COLS = 4, 5
#: The rows from which a player holding the ball can score (the goals' mouths).
GOAL_ROWS = (1, 2)
#: Action names; an action is its index in this tuple, the same for both players.
ACTIONS = ("N", "S", "E", "W", "stand")
#: Action indices.
NORTH, SOUTH, EAST, WEST, STAND = range(5)
#: Player indices, as used by :attr:`SoccerState.ball` (A is the first player).
PLAYER_A, PLAYER_B = 0, 1
#: Start cells ``(row, col)`` of A and B (figure 1 of the paper).
A_START, B_START = (1, 3), (2, 1)
#: The two move orders.
MOVES = ("alternating", "simultaneous")
#: Default number of game steps before a game is truncated (the paper's 50 moves).
DEFAULT_HORIZON = 50
#: Default reward for a goal (the paper's reinforcement of 1000).
DEFAULT_GOAL_REWARD = 1000.0

_DELTAS = ((-1, 0), (1, 0), (0, 1), (0, -1), (0, 0))  # (d_row, d_col) of N, S, E, W, stand
# Column a holder must step into to score: A beyond the left end, B beyond the right end.
_SCORING_COLUMN = (-1, N_COLS)
_NAMES = ("A", "B")


class SoccerState(NamedTuple):
    """One state of the soccer game.

    Attributes
    ----------
    a_row, a_col : int
        Cell of player A (the first player).
    b_row, b_col : int
        Cell of player B (the second player).
    ball : int
        Who holds the ball: :data:`PLAYER_A` (0) or :data:`PLAYER_B` (1).
    turn : int
        Who moves: :data:`~haml.game.FIRST` or :data:`~haml.game.SECOND` in the
        alternating game, :data:`~haml.game.BOTH` in the simultaneous one.
    """

    a_row: int
    a_col: int
    b_row: int
    b_col: int
    ball: int
    turn: int


def _check_moves(instance, attribute, value):
    if not isinstance(value, str) or value not in MOVES:
        raise ValueError(f"moves must be one of {MOVES}, got {value!r}")


def _check_horizon(instance, attribute, value):
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"horizon must be an int or None, got {value!r}")
    if value < 1:
        raise ValueError(f"horizon must be at least 1, got {value!r}")


def _check_goal_reward(instance, attribute, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"goal_reward must be a real number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"goal_reward must be finite and positive, got {value!r}")


def _optional_int(value):
    return value if value is None or isinstance(value, bool) or not isinstance(
        value, numbers.Integral) else int(value)


def _real_to_float(value):
    return float(value) if isinstance(value, numbers.Real) and not isinstance(
        value, bool) else value


@attrs.frozen
class SoccerRules:
    """The rules of Littman's soccer, one state at a time (a :class:`haml.game.Rules`).

    Parameters
    ----------
    moves : {"alternating", "simultaneous"}
        Move order: one player per step, the holder first (the paper), or both players at
        once executed in a random order (Littman 1994). See the module docstring.
    horizon : int or None
        Number of game steps after which a game is truncated as a draw (default 50). In
        the alternating game a step is one player's move. None: no truncation.
    goal_reward : float
        Reward to A for its goal; B's goal pays ``-goal_reward`` to A (default 1000).

    Raises
    ------
    ValueError
        If ``moves`` is unknown, ``horizon < 1``, or ``goal_reward`` is not finite and
        positive.
    TypeError
        If ``horizon`` is not an int (or None), or ``goal_reward`` is not a real number.
    """

    moves: str = attrs.field(default="alternating", validator=_check_moves)
    horizon: int | None = attrs.field(default=DEFAULT_HORIZON, converter=_optional_int,
                                      validator=_check_horizon)
    goal_reward: float = attrs.field(default=DEFAULT_GOAL_REWARD, converter=_real_to_float,
                                     validator=_check_goal_reward)

    @property
    def n_actions(self) -> tuple[int, int]:
        """``(5, 5)``: N, S, E, W, stand for each player."""
        return len(ACTIONS), len(ACTIONS)

    @property
    def name(self) -> str:
        """A name for the compiled game, e.g. ``"Littman soccer (alternating)"``."""
        return f"Littman soccer ({self.moves})"

    def initial_states(self) -> list[tuple[float, SoccerState]]:
        """Both players on their start cells, the ball to A or to B with probability 1/2.

        In the alternating game the holder moves first.
        """
        alternating = self.moves == "alternating"
        return [
            (0.5, SoccerState(*A_START, *B_START, ball=holder,
                              turn=(FIRST, SECOND)[holder] if alternating else BOTH))
            for holder in (PLAYER_A, PLAYER_B)
        ]

    def mover(self, state: SoccerState) -> int:
        """:data:`~haml.game.FIRST`/:data:`~haml.game.SECOND` (alternating) or ``BOTH``."""
        return state.turn

    def transitions(self, state: SoccerState, a: int, o: int
                    ) -> list[tuple[float, SoccerState, float, bool]]:
        """Outcomes ``(probability, next_state, reward to A, terminal)`` of ``(a, o)``.

        Alternating: one outcome, the mover's move (the other action is ignored), and the
        turn passes to the other player. Simultaneous: two outcomes of probability 1/2,
        A's move executed first or B's first; a goal by the first move ends the game.
        """
        if state.turn == BOTH:
            return [(0.5, *self._sequence(state, ((PLAYER_A, a), (PLAYER_B, o)))),
                    (0.5, *self._sequence(state, ((PLAYER_B, o), (PLAYER_A, a))))]
        player = PLAYER_A if state.turn == FIRST else PLAYER_B
        moved, scorer = _move(state, player, a if player == PLAYER_A else o)
        moved = moved._replace(turn=SECOND if state.turn == FIRST else FIRST)
        return [(1.0, moved, self._reward(scorer), scorer is not None)]

    def _sequence(self, state, moves):
        for player, action in moves:
            state, scorer = _move(state, player, action)
            if scorer is not None:
                return state, self._reward(scorer), True
        return state, 0.0, False

    def _reward(self, scorer):
        if scorer is None:
            return 0.0
        return self.goal_reward if scorer == PLAYER_A else -self.goal_reward

    def render(self, state: SoccerState) -> str:
        """The board as text: ``A``/``B`` the players, the holder in parentheses.

        The goals are drawn as ``[`` (left, where A scores) and ``]`` (right, where B
        scores) beside the goal rows; the last line names the holder and the mover.
        """
        lines = ["    " + "".join(f" {c} " for c in range(N_COLS))]
        for r in range(N_ROWS):
            cells = []
            for c in range(N_COLS):
                text = " . "
                for player, cell in ((PLAYER_A, (state.a_row, state.a_col)),
                                     (PLAYER_B, (state.b_row, state.b_col))):
                    if cell == (r, c):
                        name = _NAMES[player]
                        text = f"({name})" if state.ball == player else f" {name} "
                cells.append(text)
            left, right = ("[", "]") if r in GOAL_ROWS else (" ", "")
            lines.append(f"{r:>2} {left}" + "".join(cells) + right)
        to_move = {FIRST: "A", SECOND: "B", BOTH: "both"}[state.turn]
        lines.append(f"A scores in [ (left), B in ] (right); ball: {_NAMES[state.ball]}; "
                     f"to move: {to_move}")
        return "\n".join(line.rstrip() for line in lines)


def _move(state: SoccerState, player: int, action: int) -> tuple[SoccerState, int | None]:
    """Execute one player's move; returns the new state (turn unchanged) and the scorer."""
    if player == PLAYER_A:
        row, col, other = state.a_row, state.a_col, (state.b_row, state.b_col)
    else:
        row, col, other = state.b_row, state.b_col, (state.a_row, state.a_col)
    d_row, d_col = _DELTAS[action]
    new_row, new_col = row + d_row, col + d_col
    if not (0 <= new_row < N_ROWS and 0 <= new_col < N_COLS):
        if state.ball == player and row in GOAL_ROWS and new_col == _SCORING_COLUMN[player]:
            return state, player
        return state, None
    if (new_row, new_col) == other:
        return state._replace(ball=1 - player), None
    if player == PLAYER_A:
        return state._replace(a_row=new_row, a_col=new_col), None
    return state._replace(b_row=new_row, b_col=new_col), None


def soccer(moves: str = "alternating", *, horizon: int | None = DEFAULT_HORIZON,
           goal_reward: float = DEFAULT_GOAL_REWARD) -> TabularGame:
    """Littman's soccer compiled into a :class:`~haml.game.TabularGame`.

    Parameters are those of :class:`SoccerRules`. The compiled game's ``rules`` is the
    :class:`SoccerRules` and ``states[s]`` the :class:`SoccerState` of state id ``s``.
    The alternating game has 1520 reachable states (20 * 19 cell pairs, 2 holders,
    2 movers); the simultaneous one has 760.
    """
    rules = SoccerRules(moves=moves, horizon=horizon, goal_reward=goal_reward)
    return compile_game(rules, name=rules.name)


def soccer_state_fields(game: TabularGame) -> dict[str, np.ndarray]:
    """The :class:`SoccerState` fields of every state id of a compiled soccer game.

    Returns
    -------
    dict of str to ndarray (S,) int64
        Keys ``a_row, a_col, b_row, b_col, ball, turn``; entry ``s`` of each array is the
        field of ``game.states[s]``.

    Raises
    ------
    ValueError
        If ``game`` is not a soccer game compiled from :class:`SoccerRules`.
    """
    if not isinstance(game, TabularGame) or not isinstance(game.rules, SoccerRules):
        raise ValueError(f"game must be a soccer TabularGame compiled from SoccerRules, got "
                         f"{getattr(game, 'name', game)!r} with rules "
                         f"{type(getattr(game, 'rules', None)).__name__}")
    table = np.array(game.states, dtype=np.int64).reshape(-1, len(SoccerState._fields))
    return {name: table[:, i].copy() for i, name in enumerate(SoccerState._fields)}
