"""Session-steps per second of HAMMQ against a uniform random opponent on soccer.

For each batch size B and thread count, plays whole games with haml's composable parts
(the learner, the heuristic, the random player, the compiled game and ``haml.playing``) and
prints one JSON line ``{"sessions": B, "moves": ..., "threads": n,
"session_steps_per_s": x, ...}``. A session-step is one step of one session that is
still playing (idle sessions are not counted). The time includes the players' reset;
``play_only_session_steps_per_s`` leaves it out. ``threads`` is ``play(threads=...)``:
the reference loop uses one core. Each measurement runs in a fresh process, so that it
pays for its own fresh memory as a user's run does. The ratios divide by the faster of
two runs of the reference (the machine is noisy; this errs on the low side).

The reference is ``benchmarks/reference_loop.py`` (``--reference PATH`` for another):
the same experiment as one monolithic compiled loop, run in the same run, and each line
gains the ratio ``haml / reference``: compare ratios, not absolute figures (the machine
is shared).

``--warm-simplex`` also measures the learner with ``Simplex(warm_start=True)`` (each
update's eq. 2 solve from the state's last strategy) in the same run, for the warm
start's ratio (simultaneous moves: alternating soccer has no state where both move).

Run:  python benchmarks/throughput.py [--sessions 1 30 1000] [--moves alternating]
          [--threads 1 2] [--lock-step] [--warm-simplex]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from haml.games.soccer import soccer  # noqa: E402
from haml.heuristics.policy import PolicyHeuristic  # noqa: E402
from haml.heuristics.soccer import soccer_heuristic_policy  # noqa: E402
from haml.learners import hammq  # noqa: E402
from haml.playing import UniformRandom, play  # noqa: E402
from haml.solvers import Simplex  # noqa: E402
from haml.streams import SessionStreams  # noqa: E402

DEFAULT_REFERENCE = ROOT / "benchmarks" / "reference_loop.py"


def measure(n_sessions: int, moves: str, min_steps: int, threads: int = 1,
            seed: int = 0, compiled: bool = True, warm_start: bool = False) -> dict:
    """Session-steps per second of HAMMQ vs random at ``n_sessions`` sessions.

    Timed: ``play`` with the players' reset (Q of every session drawn, V and pi solved),
    as the reference times its own start of every session. ``play_only`` leaves the reset
    out.
    """
    game = soccer(moves=moves)
    learner = hammq(game, PolicyHeuristic.for_game(game, soccer_heuristic_policy(game, 0)),
                    solvers={"both": Simplex(warm_start=warm_start)})
    opponent = UniformRandom.for_game(game, 1)
    play(game, learner, opponent, 2, SessionStreams.from_seed(seed, min(n_sessions, 2)),
         progress=False)  # compile, or load numba's on-disk cache
    # whole sessions of the paper's size (5000 games) where affordable, and at least the
    # reference's own 1000 games per session (its 100 matches x 10 games), so that both
    # pay the start of a session in the same proportion
    n_games = int(np.clip(min_steps // (n_sessions * 30), 1000, 5000))
    rng = SessionStreams.from_seed(seed, n_sessions)
    t0 = time.perf_counter()
    learner.reset(n_sessions, rng)
    opponent.reset(n_sessions, rng)
    t1 = time.perf_counter()
    outcomes = play(game, learner, opponent, n_games, rng, progress=False,
                    reset_players=False, threads=threads, compiled=compiled)
    t2 = time.perf_counter()
    steps = int(outcomes.lengths.sum())
    return {"sessions": n_sessions, "moves": moves, "threads": threads,
            "path": "session loop" if compiled else "lock-step", "warm_start": warm_start,
            "session_steps_per_s": steps / (t2 - t0), "steps": steps, "games": n_games,
            "seconds": t2 - t0, "reset_seconds": t1 - t0,
            "play_only_session_steps_per_s": steps / (t2 - t1)}


def reference(path: Path) -> float | None:
    """The reference loop's session-steps per second, or None if it cannot run."""
    if not path.exists():
        return None
    out = subprocess.run([sys.executable, str(path), "--sessions", "30", "--matches", "100"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["session_steps_per_s"]


def measure_in_new_process(n_sessions: int, moves: str, min_steps: int, threads: int,
                           compiled: bool, warm_start: bool = False) -> dict:
    """:func:`measure` in a fresh Python process: each measurement pays for its own fresh
    memory (page faults of the Q tables), as a user's run does, whatever ran before it."""
    command = [sys.executable, str(Path(__file__).resolve()), "--one", moves, str(n_sessions),
               str(threads), str(int(compiled)), str(int(warm_start)),
               "--min-steps", str(min_steps)]
    out = subprocess.run(command, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, nargs="+", default=[1, 30, 1000])
    parser.add_argument("--moves", nargs="+", default=["alternating"],
                        choices=["alternating", "simultaneous"])
    parser.add_argument("--min-steps", type=int, default=4_500_000,
                        help="about this many session-steps per measurement (5000 games per "
                             "session at most, 1000 at least)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                        help="threads of play's compiled session loop (play(threads=...))")
    parser.add_argument("--reference", type=Path, default=DEFAULT_REFERENCE)
    parser.add_argument("--lock-step", action="store_true",
                        help="also measure play(compiled=False), the lock-step path (one "
                             "thread)")
    parser.add_argument("--warm-simplex", action="store_true",
                        help="also measure Simplex(warm_start=True) (one thread)")
    # one measurement, in this process: MOVES B THREADS COMPILED [WARM] (benchmarks/compare.py
    # passes the first four, to this tree and to older ones)
    parser.add_argument("--one", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        if len(args.one) not in (4, 5):
            parser.error(f"--one takes MOVES B THREADS COMPILED [WARM], got {args.one}")
        moves, b, threads, compiled, warm = (*args.one, "0")[:5]
        print(json.dumps(measure(int(b), moves, min_steps=args.min_steps,
                                 threads=int(threads), compiled=bool(int(compiled)),
                                 warm_start=bool(int(warm)))))
        return
    # the faster of two runs of the reference: the ratios err on the low side
    ref = reference(args.reference)
    if ref is not None:
        ref = max(ref, reference(args.reference))
        print(json.dumps({"reference_session_steps_per_s": ref}))
    for moves in args.moves:
        for b in args.sessions:
            runs = [(threads, True, False) for threads in args.threads]
            if args.lock_step:
                runs.append((1, False, False))
            if args.warm_simplex:
                runs.append((1, True, True))
            for threads, compiled, warm in runs:
                row = measure_in_new_process(b, moves, args.min_steps, threads, compiled,
                                             warm)
                if ref is not None:
                    row["ratio_to_reference"] = row["session_steps_per_s"] / ref
                print(json.dumps(row), flush=True)
    if ref is not None:
        print(json.dumps({"reference_session_steps_per_s": reference(args.reference)}))


if __name__ == "__main__":
    main()
