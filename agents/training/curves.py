"""Learning curves from logged training episodes: one run, or the mean and spread over
seeds on a common grid of env steps."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np


def binned(episodes: list[dict], edges: np.ndarray) -> np.ndarray:
    """Mean return of the episodes that ended in each bin of env steps (NaN when none)."""
    t = np.array([e["timesteps"] for e in episodes], float)
    r = np.array([e["return"] for e in episodes], float)
    out = np.full(len(edges) - 1, np.nan)
    if len(t) == 0:
        return out
    which = np.digitize(t, edges[1:-1])  # bin i holds edges[i] < t <= edges[i+1] (roughly)
    for i in range(len(out)):
        sel = which == i
        if sel.any():
            out[i] = r[sel].mean()
    return out


def plot_runs(runs: dict[str, list[list[dict]]], path: str | Path, title: str, bins: int = 20,
              references: dict[str, float] | None = None) -> Path:
    """One line per label: the mean over its runs (seeds) of the binned episode return,
    shaded between the lowest and highest seed; horizontal lines for ``references``
    (e.g. baselines' mean returns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_max = max((e["timesteps"] for eps in runs.values() for run in eps for e in run), default=1)
    edges = np.linspace(0, t_max, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for label, seeds in runs.items():
        curves = np.array([binned(run, edges) for run in seeds])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # bins that no seed reached stay NaN
            mean, lo, hi = np.nanmean(curves, 0), np.nanmin(curves, 0), np.nanmax(curves, 0)
        ok = np.isfinite(mean)  # join the bins that hold episodes
        line, = ax.plot(centres[ok], mean[ok], marker="o", ms=3, label=f"{label} (mean of {len(seeds)})"
                        if len(seeds) > 1 else label)
        if len(seeds) > 1:
            ax.fill_between(centres[ok], lo[ok], hi[ok], color=line.get_color(), alpha=0.2, lw=0)
        else:  # one run: its episodes too
            ax.plot([e["timesteps"] for e in seeds[0]], [e["return"] for e in seeds[0]], ".",
                    color=line.get_color(), alpha=0.25, ms=3)
    return _finish(fig, ax, title, path, references)


def seed_band(values: np.ndarray, level: float = 0.95, reps: int = 2000, seed: int = 0):
    """Per column of ``values`` (seeds, bins; NaN: no episode in the bin) the mean over
    seeds and the percentile-bootstrap interval of that mean (seeds drawn with
    replacement); the interval is NaN where fewer than 2 seeds have the bin."""
    v = np.asarray(values, float)
    mean, lo, hi = (np.full(v.shape[1], np.nan) for _ in range(3))
    rng = np.random.default_rng(seed)
    for j in range(v.shape[1]):
        x = v[np.isfinite(v[:, j]), j]
        if x.size:
            mean[j] = x.mean()
        if x.size >= 2:
            boot = x[rng.integers(0, x.size, (reps, x.size))].mean(axis=1)
            lo[j], hi[j] = np.percentile(boot, [50 * (1 - level), 50 * (1 + level)])
    return mean, lo, hi


def plot_bands(curves: dict[str, dict], path: str | Path, title: str,
               references: dict[str, float] | None = None) -> Path:
    """One line per label: the mean over seeds of the binned training return (``curves[label]``:
    ``edges`` and per seed ``returns``, None for an empty bin), with its 95 % bootstrap band
    over seeds; horizontal lines for ``references`` (the baselines' test means)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for label, c in curves.items():
        edges = np.asarray(c["edges"], float)
        centres = 0.5 * (edges[1:] + edges[:-1])
        v = np.array([[np.nan if r is None else r for r in run] for run in c["returns"]], float)
        mean, lo, hi = seed_band(v)
        ok = np.isfinite(mean)
        line, = ax.plot(centres[ok], mean[ok], marker="o", ms=3, label=f"{label} (mean of {len(v)} seeds)")
        band = ok & np.isfinite(lo)
        if band.any():
            ax.fill_between(centres[band], lo[band], hi[band], color=line.get_color(), alpha=0.2, lw=0)
    return _finish(fig, ax, title, path, references)


def _finish(fig, ax, title: str, path, references: dict[str, float] | None) -> Path:
    """The baselines' horizontal lines, the labels and legend; the figure saved as PNG."""
    import matplotlib.pyplot as plt

    styles = iter(zip(["--", ":", "-.", (0, (5, 2, 1, 2)), (0, (1, 3))],
                      ["0.35", "tab:red", "tab:green", "tab:purple", "tab:brown"]))
    for label, value in (references or {}).items():
        ls, colour = next(styles, ("--", "0.35"))
        ax.axhline(value, color=colour, ls=ls, lw=1.3, label=label)
    ax.set_xlabel("env steps")
    ax.set_ylabel("training episode return")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
