"""Heuristic providers for haml (``H_t(s, a, o)`` of eq. 5 and 6 of the paper).

- :mod:`heuristics.soccer`: the soccer heuristic policy of the paper's figure 2,
  :func:`soccer_heuristic_policy`.
"""

from heuristics.soccer import NO_SUGGESTION, soccer_heuristic_policy

__all__ = ["NO_SUGGESTION", "soccer_heuristic_policy"]
