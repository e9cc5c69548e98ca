"""Session-steps per second of Minimax-Q with ``Simplex(warm_start=True)`` against the default.

On random simultaneous games (``haml.games.random_games``, 200 states, ``A x A`` actions,
seed 0) and on Littman's simultaneous soccer, Minimax-Q against a uniform random opponent
plays B = 30 sessions on the compiled session loop, once with each eq. 2 solve from
scratch (the default, ``warm_start=False``) and once with each update's solve
warm-started from the state's last strategy (haml/solvers/fast.py), in alternating
order, ``--rounds`` times. One JSON line per measurement ``{"game": ..., "actions": A,
"warm_start": w, "session_steps_per_s": x}``, then one per game with the ratio of the
medians ``{"game": ..., "warm_over_cold": r, "min": ..., "max": ...}`` (each round's
warm over its cold). Both run in this process, after a warm-up (numba's compile or its
cache): compare ratios, not absolute figures (the machine is shared).

Run:  python benchmarks/warm_start.py [--actions 5 8 12] [--rounds 3] [--games 300]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from haml.games.random_games import random_game  # noqa: E402
from haml.games.soccer import soccer  # noqa: E402
from haml.learners import minimax_q  # noqa: E402
from haml.playing import UniformRandom, play  # noqa: E402
from haml.solvers import Simplex  # noqa: E402
from haml.streams import SessionStreams  # noqa: E402


def measure(game, warm: bool, n_games: int, n_sessions: int = 30) -> float:
    """Session-steps per second of one play of ``n_games`` games per session."""
    learner = minimax_q(game, solvers=Simplex(warm_start=warm))
    opponent = UniformRandom.for_game(game, 1)
    play(game, learner, opponent, 2, SessionStreams.from_seed(0, 2), progress=False)
    t0 = time.perf_counter()
    outcomes = play(game, learner, opponent, n_games, SessionStreams.from_seed(1, n_sessions),
                    progress=False)
    return float(outcomes.lengths.sum()) / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--actions", type=int, nargs="+", default=[5, 8, 12])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--games", type=int, default=300)
    args = parser.parse_args()
    games = [("soccer", soccer(moves="simultaneous"))]
    games += [(f"random {a}x{a}", random_game(np.random.default_rng(0), n_states=200,
                                              n_actions=(a, a), movers="simultaneous",
                                              terminal_probability=0.05))
              for a in args.actions]
    for name, game in games:
        ratios = []
        for _ in range(args.rounds):
            speed = {}
            for warm in (False, True):
                speed[warm] = measure(game, warm, args.games)
                print(json.dumps({"game": name, "actions": int(game.n_actions[0]),
                                  "warm_start": warm, "session_steps_per_s": speed[warm]}),
                      flush=True)
            ratios.append(speed[True] / speed[False])
        print(json.dumps({"game": name, "warm_over_cold": float(np.median(ratios)),
                          "min": min(ratios), "max": max(ratios)}), flush=True)


if __name__ == "__main__":
    main()
