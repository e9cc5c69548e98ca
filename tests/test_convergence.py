"""Theorem 1 and its conditions, on random small games (games/random_games.py).

Theorem 1 (Bianchi, Ribeiro and Costa 2007): Q of HAMMQ converges to Q* provided the
rewards are bounded, 0 <= gamma < 1, H is bounded and every state-action pair is visited
infinitely often; the learning rate must also meet the conditions of Minimax-Q
[Littman and Szepesvari 1996], here ``Harmonic(1, p)`` (alpha_n = (1 + n)^-p) on the
visit count of the pair, which has sum alpha = inf and sum alpha^2 < inf for 0.5 < p <= 1.

What is tested, in order:

1. ``V*`` of Shapley iteration is the unique bounded fixed point of the minimax Bellman
   equation, and ``Q*`` is a fixed point of the learners' own update.
2. Minimax-Q and HAMMQ reach ``Q*``: in deterministic games with a guaranteed,
   visit-count-based error bound; in stochastic ones to a noise tolerance.
3. The Q updates never depend on H (the proof of Theorem 1).
4. A wrong heuristic delays learning but does not prevent convergence.
5. The visitation condition matters: without exploration, against a deterministic
   opponent, a dominating heuristic leaves pairs unvisited, and their Q never moves.

The learner is always the first player; ``Q*`` of :func:`haml.exact.shapley_iteration` is
from its side. In a single-mover state the rules ignore one action, the learner updates
the whole slice of the other, and ``Q*`` is constant along the ignored axis; with
``alpha_0 = 1`` the first update makes the learned slice constant too, so every entry
is compared (:func:`test_single_mover_slices_coincide_with_q_star` checks this).
"""

from __future__ import annotations

import attrs
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from haml.exact import ShapleySolution, exploitability, shapley_iteration
from haml.exploration import EpsilonGreedy, Greedy
from haml.game import BOTH, FIRST, SECOND, TabularGame
from haml.learners import MinimaxLearner, hammq, minimax_q
from haml.play import FixedPolicy, UniformRandom, play
from haml.schedules import Harmonic
from haml.streams import SessionStreams
from heuristics.policy import PolicyHeuristic
from tests.strategies_games import GameSpec, game_specs
from tests.toys import TableHeuristic

#: Shapley iteration's tolerance: Q* is then within gamma * 1e-12 / (1 - gamma) of exact.
SHAPLEY_TOLERANCE = 1e-12

#: Rounding and Q*'s own error in comparisons that hold exactly in exact arithmetic.
SLACK = 1e-9

SESSIONS = 8

deterministic_games = game_specs()
stochastic_games = game_specs(n_outcomes=(2, 3))


# --- helpers -----------------------------------------------------------------------------


def solve(game: TabularGame, gamma: float) -> ShapleySolution:
    return shapley_iteration(game, gamma, tolerance=SHAPLEY_TOLERANCE)


def q_errors(q: np.ndarray, q_star: np.ndarray) -> np.ndarray:
    """``max |Q_b - Q*|`` over every state and action pair, per session: ``(B,)``."""
    return np.abs(q - q_star[None]).max(axis=(1, 2, 3))


def value_scale(spec: GameSpec, gamma: float) -> float:
    """``c / (1 - gamma)``: the bound on ``|V*|`` and ``|Q*|`` for rewards ``|r| <= c``."""
    return spec.reward_bound / (1.0 - gamma)


@attrs.frozen
class Checkpoint:
    """The state of a batch of sessions between two :func:`play` calls."""

    steps: np.ndarray  # (B,) steps each session has executed
    visits: np.ndarray  # (B, S, A, O) updates of every pair
    errors: np.ndarray  # (B,) max |Q - Q*|


def checkpoint(learner: MinimaxLearner, q_star: np.ndarray) -> Checkpoint:
    return Checkpoint(learner.steps.copy(), learner.visits.copy(), q_errors(learner.q, q_star))


def train(game, learner, opponent, streams, q_star, *, min_visits, max_steps,
          games_per_chunk=10):
    """Play chunks of games until every pair of every session has ``min_visits`` updates.

    Returns the initial Q ``(B, S, A, O)`` and a checkpoint before the first game and
    after every chunk. Stops early after ``max_steps`` steps of the slowest session.
    """
    learner.reset(streams.n_sessions, streams)
    opponent.reset(streams.n_sessions, streams)
    q0 = learner.q.copy()
    history = [checkpoint(learner, q_star)]
    while learner.visits.min() < min_visits and learner.steps.min() < max_steps:
        play(game, learner, opponent, games_per_chunk, streams, reset_players=False)
        history.append(checkpoint(learner, q_star))
    return q0, history


def keep_product(rate, n0: np.ndarray, n1: np.ndarray) -> np.ndarray:
    """``prod_{n0 <= n < n1} (1 - rate(n))`` element-wise (1 where ``n0 == n1``)."""
    top = int(n1.max()) + 1
    keep = 1.0 - np.asarray(rate(np.arange(top)), dtype=np.float64)
    zero = keep <= 0.0  # alpha_n = 1 wipes out the past
    logs = np.zeros(top + 1)
    logs[1:] = np.cumsum(np.log(np.where(zero, 1.0, keep)))
    zeros = np.zeros(top + 1, np.int64)
    zeros[1:] = np.cumsum(zero)
    return np.exp(logs[n1] - logs[n0]) * (zeros[n1] == zeros[n0])


def epoch_bounds(history, rate, gamma: float):
    """The guaranteed error of a deterministic game, from the visit counts alone.

    In a deterministic game the target of a pair ``(s, a, o)`` is ``r + gamma V(s')``
    with ``r + gamma V*(s') = Q*(s, a, o)`` exactly, and ``|V(s') - V*(s')| <=
    max |Q - Q*|`` (the value of a matrix game is 1-Lipschitz in the sup norm). So
    ``e' = (1 - alpha) e + alpha gamma d`` with ``|d| <= D``, the current sup error:
    ``D`` never increases, and after a stretch in which a pair's rates were
    ``alpha_{n0} .. alpha_{n1 - 1}`` its error is at most ``(P + (1 - P) gamma) D``,
    ``P = prod (1 - alpha_n)``. Per session, the checkpoints are cut into epochs in which
    every pair is updated at least once; an epoch multiplies the bound by
    ``rho = max over pairs of P + (1 - P) gamma < 1``, and the product of the rhos goes to
    0 exactly when sum alpha = inf and every pair is visited infinitely often.

    Returns the final bound ``(B,)`` and, per session, the list of epochs ``(k0, k1, rho)``.
    """
    visits = np.stack([c.visits for c in history])
    errors = np.stack([c.errors for c in history])
    n_checkpoints, n_sessions = errors.shape
    bound = errors[0].copy()
    epochs = []
    for b in range(n_sessions):
        start, mine = 0, []
        for k in range(1, n_checkpoints):
            if np.all(visits[k, b] > visits[start, b]):
                keep = keep_product(rate, visits[start, b], visits[k, b])
                rho = float((keep + (1.0 - keep) * gamma).max())
                mine.append((start, k, rho))
                bound[b] *= rho
                start = k
        epochs.append(mine)
    return bound, epochs


def worst_action_policy(game: TabularGame, q_star: np.ndarray) -> np.ndarray:
    """The first player's action of lowest guaranteed ``Q*`` in each state it moves in.

    ``-1`` (no suggestion) where only the second player moves.
    """
    worst = q_star.min(axis=2).argmin(axis=1)
    return np.where(np.asarray(game.mover) == SECOND, -1, worst)


@attrs.frozen
class LearnerSpec:
    """Minimax-Q, or HAMMQ with a bounded heuristic: a table or eq. 6 from a policy."""

    heuristic: str  # "none", "table", "initial" or "current"
    epsilon: float
    seed: int
    scale: float = 1.0  # of the table heuristic

    def build(self, game: TabularGame, rate, gamma: float) -> MinimaxLearner:
        options = dict(learning_rate=rate, learning_rate_clock="visits", discount=gamma,
                       exploration=EpsilonGreedy(self.epsilon))
        if self.heuristic == "none":
            return minimax_q(game, **options)
        rng = np.random.default_rng(self.seed)
        S, (A, O) = game.n_states, game.n_actions
        if self.heuristic == "table":
            h = TableHeuristic(self.scale * rng.uniform(-1.0, 1.0, size=(S, A, O)))
        else:
            h = PolicyHeuristic.for_game(game, rng.integers(0, A, size=S),
                                         q_source=self.heuristic)
        return hammq(game, h, **options)


learner_specs = st.builds(
    LearnerSpec, heuristic=st.sampled_from(["none", "table", "initial", "current"]),
    epsilon=st.sampled_from([0.2, 0.5, 1.0]), seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([1.0, 10.0]))


# --- 1. the minimax Bellman equation ---------------------------------------------------


@settings(max_examples=20)
@given(spec=game_specs(n_outcomes=(1, 3), reward_range=((-1.0, 1.0), (0.0, 5.0))),
       gamma=st.sampled_from([0.0, 0.5, 0.9]), seed=st.integers(0, 2**32 - 1))
def test_v_star_is_the_unique_bounded_fixed_point(spec, gamma, seed):
    """|V*| <= c / (1 - gamma) (bounded rewards, gamma < 1), and Shapley's operator is a
    gamma-contraction, so iteration from any start, however far, reaches the same V*.
    (tests/test_exact.py checks V* = val[B(V*)] against an independent LP.)"""
    game = spec.game()
    solution = solve(game, gamma)
    scale = value_scale(spec, gamma)
    assert np.all(np.abs(solution.V) <= scale + SLACK)
    assert np.all(np.abs(solution.Q) <= scale + SLACK)
    start = np.random.default_rng(seed).uniform(-1e3, 1e3, size=game.n_states)
    for accelerate in (False, True):
        other = shapley_iteration(game, gamma, tolerance=SHAPLEY_TOLERANCE,
                                  initial_values=start, accelerate=accelerate)
        # both are within gamma * tolerance / (1 - gamma) of the fixed point
        np.testing.assert_allclose(other.V, solution.V, rtol=0, atol=SLACK)


@settings(max_examples=10)
@given(spec=deterministic_games, learner=learner_specs,
       gamma=st.sampled_from([0.0, 0.5, 0.9]))
def test_q_star_is_a_fixed_point_of_the_learners_update(spec, learner, gamma):
    """Started at Q* in a deterministic game, Minimax-Q and HAMMQ stay at Q*: every
    target ``r + gamma V(s')`` (V from the learner's own stage solvers, bootstrapped
    through truncation, not through terminal outcomes) equals Q*(s, a, o)."""
    game = spec.game()
    solution = solve(game, gamma)
    agent = learner.build(game, Harmonic(1.0, 0.6), gamma)
    streams = SessionStreams.from_seed(learner.seed, 4)
    agent.reset(4, streams)
    agent.q[:] = solution.Q
    agent.v[:] = solution.V
    agent.pi[:] = solution.first_strategy
    play(game, agent, UniformRandom(game.n_actions[1]), 30, streams, reset_players=False)
    assert agent.visits.sum() > 0
    assert q_errors(agent.q, solution.Q).max() <= SLACK * value_scale(spec, gamma)
    np.testing.assert_allclose(agent.v, np.broadcast_to(solution.V, agent.v.shape), rtol=0,
                               atol=SLACK * value_scale(spec, gamma))
