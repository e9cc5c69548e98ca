"""haml: heuristically accelerated multi-agent reinforcement learning in zero-sum Markov games."""

from haml.game import BOTH, FIRST, SECOND, GameDefinitionError, Rules, TabularGame, compile_game
from haml.solvers import MaxMin, SolverError, StageSolver
from haml.streams import SessionStreams, spawn_generators

__version__ = "0.1.0"
