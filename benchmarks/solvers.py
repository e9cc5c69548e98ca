"""Seconds per game of the stage-game solvers on batches of random 5x5 games.

Solves batches of 1, 30 and 1000 random 5x5 zero-sum games (standard normal payoffs:
the value and maximin strategy of eq. 2) with the fast compiled ``Simplex``, the cvxpy
reference ``LinearProgram`` and ``ScipyLinprog`` (scipy.optimize.linprog, HiGHS), all
in one run, and prints one JSON line per solver and batch:
``{"solver": name, "batch": N, "seconds_per_game": x}``. Each figure is the median over
repeats of one ``solve`` call on the whole batch, divided by the batch size, after a
warm-up (numba compilation or its on-disk cache, cvxpy's problem construction). The LP
references solve games one at a time, so at batch 1000 they are timed on a subset of
``--subset`` games of the batch, reported per game.

A summary of the speed-ups of ``Simplex`` over the references goes to stderr. Compare
ratios, not absolute figures: the machine is shared.

Run:  python benchmarks/solvers.py [--batches 1 30 1000] [--repeats 7] [--subset 100]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from haml.solvers import LinearProgram, ScipyLinprog, Simplex  # noqa: E402

N_ACTIONS = 5


@contextlib.contextmanager
def quiet_stdout():
    """Send file descriptor 1 to /dev/null: HiGHS prints a banner there once per process."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def seconds_per_game(solver, payoffs: np.ndarray, repeats: int, min_seconds: float) -> float:
    """Median over ``repeats`` of the time of ``solver.solve(payoffs)``, per game.

    A fast call is repeated within one measurement until it lasts ``min_seconds``, so
    that a microsecond call is not lost in the timer's resolution.
    """
    n_calls = 1
    while True:
        t0 = time.perf_counter()
        for _ in range(n_calls):
            solver.solve(payoffs)
        elapsed = time.perf_counter() - t0
        if elapsed >= min_seconds:
            break
        n_calls *= 2
    times = [elapsed / n_calls]
    for _ in range(repeats - 1):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            solver.solve(payoffs)
        times.append((time.perf_counter() - t0) / n_calls)
    return statistics.median(times) / len(payoffs)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 30, 1000])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--subset", type=int, default=100,
                        help="games of a larger batch timed for the LP references")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    solvers = {"Simplex": Simplex(), "LinearProgram (cvxpy)": LinearProgram(),
               "ScipyLinprog (HiGHS)": ScipyLinprog()}
    warm_up = rng.normal(size=(4, N_ACTIONS, N_ACTIONS))
    with quiet_stdout():
        for solver in solvers.values():
            solver.solve(warm_up)

    results: dict[tuple[str, int], float] = {}
    for batch in args.batches:
        payoffs = rng.normal(size=(batch, N_ACTIONS, N_ACTIONS))
        for name, solver in solvers.items():
            fast = name == "Simplex"
            timed = payoffs if fast else payoffs[:args.subset]
            # The references take ~1 ms a game: fewer repeats, on at most --subset games.
            x = seconds_per_game(solver, timed, min_seconds=0.05,
                                 repeats=args.repeats if fast else min(args.repeats, 3))
            results[name, batch] = x
            print(json.dumps({"solver": name, "batch": batch, "seconds_per_game": x}),
                  flush=True)

    for batch in args.batches:
        fast = results["Simplex", batch]
        ratios = ", ".join(f"{results[name, batch] / fast:,.0f}x faster than {name}"
                           for name in solvers if name != "Simplex")
        print(f"batch {batch}: Simplex {fast * 1e6:.2f} us/game, {ratios}", file=sys.stderr)


if __name__ == "__main__":
    main()
