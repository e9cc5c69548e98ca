"""Throughput of HAMMQ with each learned heuristic against the fixed figure-2 heuristic.

HAMMQ (the paper's parameters) against a uniform random opponent on Littman's soccer, a
batch of B sessions (30 by default), whole sessions of 5000 games (500 matches of 10):
one JSON line per heuristic ``{"heuristic": ..., "path": ..., "session_steps_per_s": x,
"ratio_to_figure2": r, "ratios_by_round": [...], ...}``, where ``path`` is the one
:func:`haml.explain` gives. Each measurement runs in a fresh process, timed from the
players' reset to the end of play; ``--repeat`` rounds each measure every heuristic once,
in turn (so the machine's other work falls on all of them alike). A heuristic's
``session_steps_per_s`` is its best round's, ``ratio_to_figure2`` that over the figure-2
heuristic's best (issue 12 asks for at least 1 / 1.5 = 0.67), and ``ratios_by_round``
each round's ratio to that round's figure-2 measurement.

The transferred and case-based heuristics come from a Minimax-Q learner trained first
(``--source-games`` games per session, saved with haml.persist; its greedy policy's
games give the cases); the heuristic from exploration is rebuilt every
``--refresh-every`` games.

Run:  python benchmarks/learned_heuristics.py [--sessions 30] [--games 5000]
          [--moves alternating] [--refresh-every 100] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from haml import SessionStreams, UniformRandom, explain, hammq, minimax_q, play  # noqa: E402
from haml.games.soccer import soccer  # noqa: E402
from haml.heuristics import (  # noqa: E402
    CaseBase,
    ExplorationHeuristic,
    PolicyHeuristic,
    SoccerDescription,
    case_based_heuristic,
    cases_from_play,
    soccer_heuristic_policy,
    source_policy_from_saved,
    transfer_heuristic,
)
from haml.persist import load_policy, read_unit, save_player, write_unit  # noqa: E402

HEURISTICS = ("figure2", "transfer", "cases", "exploration")


def prepare(folder: Path, moves: str, source_games: int) -> None:
    """The earlier learner (saved) and its cases, for the transfer and case heuristics."""
    game = soccer(moves=moves)
    source = minimax_q(game)
    play(game, source, UniformRandom(5), source_games, SessionStreams.from_seed(100, 8),
         progress=False)
    save_player(folder / "source", source)
    s, a, o = cases_from_play(game, load_policy(folder / "source.npz"), UniformRandom(5), 50,
                              SessionStreams.from_seed(101, 8))
    base = CaseBase.from_steps(game, 0, s, a, o, SoccerDescription())
    write_unit(folder / "cases", "cases", {"problems": base.problems, "keys": base.keys,
                                           "actions": base.actions,
                                           "outcomes": base.outcomes})


def build(kind: str, game, folder: Path, refresh_every: int):
    if kind == "figure2":
        return PolicyHeuristic.for_game(game, soccer_heuristic_policy(game, 0))
    if kind == "transfer":
        return transfer_heuristic(game, source_policy_from_saved(folder / "source.npz"))
    if kind == "cases":
        arrays, _ = read_unit(folder / "cases.npz", "cases")
        return case_based_heuristic(game, CaseBase(arrays["problems"], arrays["keys"],
                                                   arrays["actions"], arrays["outcomes"]),
                                    SoccerDescription())
    return ExplorationHeuristic.for_game(game, 0, refresh_every=refresh_every)


def measure(kind: str, folder: Path, moves: str, n_sessions: int, n_games: int,
            refresh_every: int, seed: int = 0) -> dict:
    game = soccer(moves=moves)
    opponent = UniformRandom(5)
    warm = hammq(game, build(kind, game, folder, refresh_every))  # compile or load caches
    play(game, warm, opponent, 2 * refresh_every if kind == "exploration" else 2,
         SessionStreams.from_seed(seed, 2), progress=False)
    learner = hammq(game, build(kind, game, folder, refresh_every))
    rng = SessionStreams.from_seed(seed, n_sessions)
    t0 = time.perf_counter()
    learner.reset(n_sessions, rng)
    opponent.reset(n_sessions, rng)
    path = explain(game, learner, opponent, rng).path
    outcomes = play(game, learner, opponent, n_games, rng, progress=False,
                    reset_players=False)
    seconds = time.perf_counter() - t0
    steps = int(outcomes.lengths.sum())
    return {"heuristic": kind, "path": path, "sessions": n_sessions, "moves": moves,
            "games": n_games, "refresh_every": refresh_every if kind == "exploration"
            else None, "steps": steps, "seconds": seconds,
            "session_steps_per_s": steps / seconds,
            "goals_per_game": float((outcomes.returns > 0).mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=30)
    parser.add_argument("--games", type=int, default=5000)
    parser.add_argument("--moves", default="alternating",
                        choices=["alternating", "simultaneous"])
    parser.add_argument("--refresh-every", type=int, default=100)
    parser.add_argument("--source-games", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3,
                        help="rounds, each measuring every heuristic once (default 3)")
    parser.add_argument("--one", nargs=2, metavar=("HEURISTIC", "FOLDER"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat must be at least 1, got {args.repeat}")
    if args.one:
        kind, folder = args.one
        print(json.dumps(measure(kind, Path(folder), args.moves, args.sessions, args.games,
                                 args.refresh_every)))
        return
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        prepare(folder, args.moves, args.source_games)
        rounds = []
        for _ in range(args.repeat):
            rows = {}
            for kind in HEURISTICS:
                cmd = [sys.executable, str(Path(__file__).resolve()), "--one", kind,
                       str(folder), "--sessions", str(args.sessions), "--games",
                       str(args.games), "--moves", args.moves, "--refresh-every",
                       str(args.refresh_every)]
                out = subprocess.run(cmd, capture_output=True, text=True, check=True)
                rows[kind] = json.loads(out.stdout.strip().splitlines()[-1])
            rounds.append(rows)
        best = {kind: max((r[kind] for r in rounds), key=lambda x: x["session_steps_per_s"])
                for kind in HEURISTICS}
        for kind in HEURISTICS:
            row = dict(best[kind])
            row["ratio_to_figure2"] = (row["session_steps_per_s"]
                                       / best["figure2"]["session_steps_per_s"])
            row["ratios_by_round"] = [r[kind]["session_steps_per_s"]
                                      / r["figure2"]["session_steps_per_s"] for r in rounds]
            print(json.dumps(row), flush=True)

if __name__ == "__main__":
    main()
