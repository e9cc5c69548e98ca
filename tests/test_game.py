"""Compiling scalar rules into a TabularGame, and the batched simulator."""

import attrs
import numpy as np
import pytest

from haml.game import BOTH, FIRST, SECOND, GameDefinitionError, TabularGame, compile_game
from haml.testing import ConformanceError, check_game, check_rules
from tests.toys import Coin, FromFunction, Loop, TwoStep, two_step


def test_two_step_compiles_to_hand_worked_arrays():
    g = two_step()
    assert g.n_states == 2 and g.n_actions == (3, 3)
    assert g.states == ("A", "B")
    np.testing.assert_array_equal(g.mover, [FIRST, SECOND])
    np.testing.assert_array_equal(g.next_state[0, :, :, 0], 1)
    np.testing.assert_array_equal(g.reward[0, :, 0, 0], [0, 1, 2])
    np.testing.assert_array_equal(g.reward[1, 0, :, 0], [0, -2, -4])
    assert g.terminal[1].all() and not g.terminal[0].any()
    assert g.is_alternating
    check_rules(TwoStep())


def test_stochastic_outcomes_and_initial_distribution_are_sampled_at_their_rates():
    g = compile_game(Coin())
    check_rules(Coin())
    rng = np.random.default_rng(0)
    n = 40000
    starts = g.reset(n, rng)
    assert np.mean(starts == g.state_id(0)) == pytest.approx(0.25, abs=0.01)
    s0 = np.full(n, g.state_id(0))
    s2, r, done = g.step(s0, np.zeros(n, np.int64), np.ones(n, np.int64), rng)
    assert np.mean(s2 == g.state_id(1)) == pytest.approx(0.3, abs=0.01)
    np.testing.assert_array_equal(r[s2 == g.state_id(2)], 1.0)
    assert not done.any()


def test_horizon_is_kept_and_swapped_view_negates_and_transposes():
    g = compile_game(Loop(payoffs=((1.0, 2.0), (3.0, 4.0)), horizon=7))
    assert g.horizon == 7
    sw = g.swapped()
    np.testing.assert_array_equal(sw.reward[0, :, :, 0], -g.reward[0, :, :, 0].T)
    alt = two_step().swapped()
    np.testing.assert_array_equal(alt.mover, [SECOND, FIRST])
    assert g.as_seen_by(0) is g
    with pytest.raises(ValueError, match="player"):
        g.as_seen_by(2)


def test_merging_equal_outcomes():
    g = compile_game(FromFunction(lambda s, a, o: [(0.5, 0, 1.0, True), (0.5, 0, 1.0, True)]))
    assert g.prob.shape[3] == 1 and g.prob[0, 0, 0, 0] == 1.0


def _rules(**override):
    @attrs.frozen
    class Bad:
        n_actions: tuple = (2, 2)
        horizon: int | None = None
        probs: tuple = (0.5, 0.5)
        reward: float = 1.0
        who: int = BOTH
        depend: bool = False

        def initial_states(self):
            return [(1.0, 0)]

        def mover(self, s):
            return self.who

        def transitions(self, s, a, o):
            r = self.reward + (o if self.depend else 0)
            return [(self.probs[0], 0, r, True), (self.probs[1], 0, -r, True)]

        def render(self, s):
            return "."

    return Bad(**override)


@pytest.mark.parametrize("override, match", [
    ({"probs": (0.5, 0.6)}, "sum to 1"),
    ({"probs": (-0.5, 1.5)}, "probability"),
    ({"reward": float("nan")}, "reward must be finite"),
    ({"reward": float("inf")}, "reward must be finite"),
    ({"who": 7}, "mover"),
    ({"n_actions": (2, 0)}, "n_actions"),
    ({"n_actions": (2,)}, "n_actions"),
    ({"who": FIRST, "depend": True}, "depends on the second player's action"),
])
def test_inconsistent_rules_raise(override, match):
    with pytest.raises(GameDefinitionError, match=match):
        compile_game(_rules(**override))


def test_game_definition_error_is_a_value_error():
    assert issubclass(GameDefinitionError, ValueError)


def test_too_many_states_raise_instead_of_hanging():
    counter = FromFunction(lambda s, a, o: [(1.0, s + 1, 0.0, False)])
    with pytest.raises(ValueError, match="max_states"):
        compile_game(counter, max_states=100)


def test_tabular_game_validates_arrays():
    g = two_step()
    fields = {f: getattr(g, f) for f in ("next_state", "prob", "reward", "terminal", "mover",
                                         "initial_state", "initial_prob")}
    bad = dict(fields, reward=np.where(g.prob > 0, np.nan, 0.0))
    with pytest.raises(GameDefinitionError, match="reward"):
        TabularGame(**bad)
    bad = dict(fields, initial_prob=np.array([0.5]))
    with pytest.raises(GameDefinitionError, match="initial"):
        TabularGame(**bad)
    with pytest.raises(GameDefinitionError, match="horizon"):
        TabularGame(**fields, horizon=0)


def test_reset_and_step_check_their_inputs():
    g = two_step()
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_sessions"):
        g.reset(0, rng)
    with pytest.raises(TypeError, match="n_sessions"):
        g.reset(2.0, rng)
    with pytest.raises(ValueError, match="actions"):
        g.check_actions(np.array([0]), np.array([3]), np.array([0]))
    with pytest.raises(ValueError, match="not a reachable state"):
        g.state_id("Z")


def test_check_game_catches_a_broken_simulator():
    g = two_step()

    class Lying(TabularGame):
        def step(self, states, actions, other_actions, rng):
            s2, r, done = super().step(states, actions, other_actions, rng)
            return s2, r + 1.0, done

    fields = {f: getattr(g, f) for f in ("next_state", "prob", "reward", "terminal", "mover",
                                         "initial_state", "initial_prob")}
    check_game(g)
    with pytest.raises(ConformanceError, match="no probability"):
        check_game(Lying(**fields))


def test_render_goes_through_the_rules():
    g = two_step()
    assert g.render(1) == "B"
