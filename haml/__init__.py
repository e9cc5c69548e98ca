"""haml: heuristically accelerated multi-agent reinforcement learning in zero-sum Markov games.

The core package: games compiled to arrays (:mod:`haml.game`), stage-game solvers
(:mod:`haml.solvers`), exploration rules, the heuristic protocol, the learner skeleton
and its variants (:mod:`haml.learners`), batched play, exact solution, experiments and
statistics. Rule sets live in the ``games`` package and heuristic providers in
``heuristics``; this package never imports either.
"""

from haml.exploration import Boltzmann, EpsilonGreedy, Exploration, Greedy
from haml.game import BOTH, FIRST, SECOND, GameDefinitionError, Rules, TabularGame, compile_game
from haml.heuristic import Heuristic, LearningHeuristic, Transition
from haml.learners import (
    MinimaxLearner,
    Spreading,
    hammq,
    minimax_q,
    minimax_q_lambda,
    minimax_qs,
    minimax_sarsa,
)

# ``play`` the function stays in haml.play: binding it here would hide the module
from haml.play import FixedPolicy, Outcomes, Player, UniformRandom
from haml.schedules import Alternating, Constant, ExponentialDecay, Harmonic, Until
from haml.solvers import LinearProgram, MaxMin, ScipyLinprog, Simplex, SolverError, StageSolver
from haml.streams import SessionStreams, spawn_generators

__version__ = "0.1.0"

__all__ = [
    "BOTH",
    "FIRST",
    "SECOND",
    "Alternating",
    "Boltzmann",
    "Constant",
    "EpsilonGreedy",
    "Exploration",
    "ExponentialDecay",
    "FixedPolicy",
    "GameDefinitionError",
    "Greedy",
    "Harmonic",
    "Heuristic",
    "LearningHeuristic",
    "LinearProgram",
    "MaxMin",
    "MinimaxLearner",
    "Outcomes",
    "Player",
    "Rules",
    "ScipyLinprog",
    "SessionStreams",
    "Simplex",
    "SolverError",
    "Spreading",
    "StageSolver",
    "TabularGame",
    "Transition",
    "UniformRandom",
    "Until",
    "compile_game",
    "hammq",
    "minimax_q",
    "minimax_q_lambda",
    "minimax_qs",
    "minimax_sarsa",
    "spawn_generators",
]
