"""Rule sets for haml: Littman's soccer and matrix games, each compiled to a TabularGame.

- :mod:`games.soccer`: Littman's 4x5 grid soccer, alternating (the paper's section 5) or
  simultaneous (Littman 1994) moves: ``from games.soccer import soccer``; the rules
  classes :class:`SoccerRules` and :class:`SoccerState` are also exported here.
- :mod:`games.matrix`: matrix games as one-state Markov games: :func:`matrix_game`,
  :func:`matching_pennies`, :func:`rock_paper_scissors`,
  :func:`biased_rock_paper_scissors`, :class:`MatrixGameRules`.
"""

from games.matrix import (
    MatrixGameRules,
    biased_rock_paper_scissors,
    matching_pennies,
    matrix_game,
    rock_paper_scissors,
)

# The function games.soccer.soccer is not re-exported: binding it here would hide the
# module games.soccer behind the function (``import games.soccer as m`` would give it).
from games.soccer import SoccerRules, SoccerState, soccer_state_fields

__all__ = [
    "MatrixGameRules",
    "SoccerRules",
    "SoccerState",
    "biased_rock_paper_scissors",
    "matching_pennies",
    "matrix_game",
    "rock_paper_scissors",
    "soccer_state_fields",
]
