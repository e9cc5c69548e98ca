"""Figures of the paper's section 5 (matplotlib, imported only when a figure is drawn).

- :func:`plot_learning_curves`: mean goal balance per match over sessions with a 95 %
  confidence band (Figures 3 and 4).
- :func:`plot_t_statistic`: Student's t per match with the critical value (Figures 5, 6).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_learning_curves", "plot_t_statistic"]


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_learning_curves(curves: dict, path, *, title: str = "", level: float = 0.95,
                         ylabel: str = "goal balance per match", x=None,
                         log: bool = False) -> Path:
    """Write a PNG of per-match curves: ``curves[label] = (B, M)`` array (sessions, matches).

    Each curve is the mean over sessions; the band is the ``level`` confidence interval
    of the mean (Student's t with B - 1 degrees of freedom). ``x`` gives the match of
    each column (default 1..M); ``log`` uses a logarithmic y axis.
    """
    from scipy import stats

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, values in curves.items():
        values = np.asarray(values, dtype=np.float64)
        matches = np.arange(1, values.shape[1] + 1) if x is None else np.asarray(x)
        keep = ~np.isnan(values).any(axis=0)
        values, matches = values[:, keep], matches[keep]
        mean = values.mean(axis=0)
        line, = ax.plot(matches, mean, label=label, lw=1)
        if values.shape[0] > 1:
            half = stats.t.ppf(0.5 + level / 2, values.shape[0] - 1) \
                * values.std(axis=0, ddof=1) / np.sqrt(values.shape[0])
            ax.fill_between(matches, mean - half, mean + half, color=line.get_color(),
                            alpha=0.25, lw=0)
    if log:
        ax.set_yscale("log")
    return _finish(plt, fig, ax, path, title, ylabel)


def plot_t_statistic(ttest, path, *, title: str = "", label: str = "t") -> Path:
    """Write a PNG of the t statistic per match with the two-sided critical values."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    t = np.clip(np.asarray(ttest.statistic, dtype=np.float64), -1e3, 1e3)
    matches = np.arange(1, t.size + 1)
    ax.plot(matches, t, lw=1, label=label)
    for sign in (1, -1):
        ax.axhline(sign * ttest.critical, color="k", ls="--", lw=0.8,
                   label="5 % critical value" if sign == 1 else None)
    ax.axhline(0, color="grey", lw=0.5)
    return _finish(plt, fig, ax, path, title, "Student's t")


def _finish(plt, fig, ax, path, title, ylabel) -> Path:
    ax.set_xlabel("match")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
